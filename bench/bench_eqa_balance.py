"""Answer balance of the embedded EQA questions, per template and per A-EQA category.

Generates ``--questions`` EQA items on a development seed and prints, per template, how many
questions it made, its answer classes with their counts, and the share of its most common answer
(what a guesser that knows the template's answer distribution but never looks would get right),
beside the category shares of A-EQA's 184 questions. Markdown, so docs/eqa.md quotes it as is.

    .venv/bin/python bench/bench_eqa_balance.py --questions 250 --seed 1000 [--blind]

``--blind`` adds each template's LLM-Match for the offline answerer given an empty map (the blind
baseline), marked by a separate offline judge instance.
"""

from __future__ import annotations

import argparse
from collections import Counter, defaultdict

from metanav.config import load_config
from metanav.sim.episodes import generate_benchmark
from metanav.sim.eqa_questions import CATEGORY_SHARES, TEMPLATES


def answer_class(template: str, answer: str) -> str:
    """Counts are grouped as the templates balance them (0 / 1 / 2 / 3+; rooms 0 / 1 / 2+)."""
    if template == "how_many_rooms" and answer.isdigit() and int(answer) >= 2:
        return "2+"
    if template.startswith("how_many") and answer.isdigit() and int(answer) >= 3:
        return "3+"
    return answer.lower()


def blind_marks(items: list[dict], config) -> dict[str, list[float]]:
    """Template → LLM-Match of the offline answerer with an empty map, judged by another instance."""
    from metanav.evaluation.scoring.metrics import llm_match_score
    from metanav.reasoning import build_backend
    from metanav.reasoning.base import AnswerRequest, JudgeRequest
    from metanav.types import GoalType, Instruction

    answerer, judge = build_backend(config.reasoning), build_backend(config.reasoning)
    out: dict[str, list[float]] = defaultdict(list)
    for item in items:
        text = answerer.answer(AnswerRequest(Instruction(GoalType.QUESTION, item["question"]), [])).text
        mark = judge.judge(JudgeRequest(item["question"], item["answer"], text, item["extra_answers"])).score
        out[item["template"]].append(llm_match_score(mark))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    parser.add_argument("--questions", type=int, default=250)
    parser.add_argument("--seed", type=int, default=1000, help="a development seed")
    parser.add_argument("--blind", action="store_true", help="also the blind answerer's LLM-Match per template")
    args = parser.parse_args()
    config = load_config()
    data = generate_benchmark("eqa", args.questions, args.seed, config)
    items = [item for content in data.values() for item in content][: args.questions]
    by_template: dict[str, Counter] = defaultdict(Counter)
    by_category: Counter = Counter()
    for item in items:
        by_template[item["template"]][answer_class(item["template"], item["answer"])] += 1
        by_category[item["category"]] += 1
    n = len(items)
    print(f"{n} questions, seed {args.seed}, {len(data)} houses\n")
    print("| category | share here | share in A-EQA |")
    print("|---|---|---|")
    total = sum(CATEGORY_SHARES.values())
    for cat, count in CATEGORY_SHARES.items():
        print(f"| {cat} | {100 * by_category[cat] / max(n, 1):.0f}% ({by_category[cat]}) | {100 * count / total:.0f}% ({count}/{total}) |")
    blind = blind_marks(items, config) if args.blind else {}
    print("\n| template | category | n | answers (count) | most common answer |" + (" blind LLM-Match |" if blind else ""))
    print("|---|---|---|---|---|" + ("---|" if blind else ""))
    for template, category in TEMPLATES.items():
        counts = by_template.get(template, Counter())
        m = sum(counts.values())
        shown = ", ".join(f"{a} {c}" for a, c in counts.most_common(6))
        if len(counts) > 6:
            shown += f", … ({len(counts)} distinct)"
        top = f"{100 * counts.most_common(1)[0][1] / m:.0f}%" if m else "-"
        row = f"| {template} | {category} | {m} | {shown} | {top} |"
        if blind:
            marks = blind.get(template, [])
            row += f" {sum(marks) / len(marks):.1f} |" if marks else " - |"
        print(row)
    if blind:
        every = [x for marks in blind.values() for x in marks]
        print(f"\nblind LLM-Match over all {len(every)} questions: {sum(every) / max(len(every), 1):.1f}")


if __name__ == "__main__":
    main()
