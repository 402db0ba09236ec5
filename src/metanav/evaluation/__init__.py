"""Evaluation: running episodes into run folders, and turning their records into the paper's numbers.

The package does two jobs, one subpackage each, so a reader looking for one need not read the other:

``run/`` — run mechanics: how episodes get run and kept. The harness (``harness``: episode sources,
worker pools or Ray, resume, outputs), one episode's loop between environment and agent
(``runner``), worker pinning and start-up (``workers``), the run folder on disk (``rundir``),
several runs over the same episodes (``experiments``), ``--dry-run`` (``plan``), the progress bar
(``progress``), the code fingerprint (``version``), the vocabulary perception is given
(``vocabulary``) and the reading of real benchmark files (``benchmark_files``). These start
processes, build environments and write files.

``scoring/`` — metrics and statistics: what the records mean. The benchmarks' metrics
(``metrics``), the success protocols (``protocols``), the seed split a number belongs to
(``seeds``), why subtasks failed (``failure_causes``), ``summary.json`` (``summary``), the paired
comparison of two runs (``paired``), the blind row of the EQA tables (``blind``), ``report.md`` and
the side-by-side tables (``report``) and how numbers are printed (``formatting``). These read
records and summaries; none of them drives an environment.

Three modules stay at the top because both jobs — and ``metanav.viz`` and ``metanav.commands`` —
import them, and they import nothing of either: ``records`` (``SubtaskRecord``, what a run writes
and scoring reads), ``config`` (the ``eval`` settings ``metanav.config`` is built from) and
``wording`` (``plural``, for the messages of both). The command-line options that ``eval``,
``ablate`` and ``sweep`` share serve the commands, so they live with them
(``metanav.commands.options``).

Imports cross between the two subpackages both ways, never in a circle: a run scores each subtask
as it ends (``runner`` → ``metrics``, ``protocols``, ``failure_causes``) and writes its outputs
(``harness`` → ``report``); scoring reads the run folder (``report``, ``paired`` → ``rundir``) and
two facts of how a run ran (``summary`` → ``runner``'s model components, ``vocabulary``'s source).
"""
