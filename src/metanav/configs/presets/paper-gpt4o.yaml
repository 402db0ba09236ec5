# The paper's full setting (§4.1) on the real stack: GPT-4o as VLM and LLM through the OpenAI API
# (key from $OPENAI_API_KEY, never stored), YOLOv8x-World boxes + SAM-L masks from local weight files,
# and the paper's camera and loop settings (the same as presets/paper.yaml):
# 1280x1280 RGB-D, 120 deg HFOV, 1.5 m high, pitched 30 deg down, <= 1.0 m per step, 50 steps per
# subtask, N_replan 3, K 5, VLM images at 360x360.
#
# Real benchmark: add  eval.data=<benchmark files>  habitat.scenes_dir=<HM3D>  (eval.env=auto picks
# habitat-sim when eval.data is set). See docs/reproducing.md.
sensor:
  width: 1280
  height: 1280
  hfov_deg: 120.0
  height_m: 1.5
  tilt_deg: -30.0
  max_step_m: 1.0
agent:
  max_steps: 50
planner:
  replan_interval: 3
reflection:
  buffer_size: 5
reasoning:
  backend: openai
  model: gpt-4o
  llm_model: ""            # "" = gpt-4o for reflection, summaries and the EQA judge too
  image_size: 360
  # Reruns of a finished configuration cost nothing: every request/answer pair is kept in SQLite.
  cache_mode: read-write
  cache_path: outputs/cache/reasoning-gpt4o.sqlite
perception:
  backend: yolo-world-sam
  # The paper's models (3D-Mem's files): put them here or override the paths. Never downloaded.
  yolo_world_weights: weights/yolov8x-world.pt
  sam_weights: weights/sam_l.pt
  device: cuda
  min_confidence: 0.1      # 3D-Mem's YOLO-World score threshold
  # Open vocabulary for YOLO-World (needs its CLIP text encoder offline: docs/reproducing.md).
  # Household categories common in HM3D and GOAT-Bench; for HM-OVON add the split's categories
  # (`metanav dataset-info --benchmark ovon ...` lists them as category_names).
  vocabulary: [armchair, bathtub, bed, bench, bicycle, blanket, book, bookshelf, bottle, bowl, box, bucket,
    cabinet, candle, carpet, ceiling lamp, chair, chest of drawers, clock, closet, clothes, coffee table,
    computer, couch, counter, cup, curtain, cushion, desk, dining table, dishwasher, door, dresser,
    exercise equipment, fan, faucet, file cabinet, fireplace, flower, flower vase, fridge, guitar, hamper,
    hat, heater, island, kitchen cabinet, lamp, laptop, laundry basket, microwave, mirror, monitor,
    nightstand, ottoman, oven, painting, parapet, person, piano, picture, pillow, plant, plate, potted plant,
    printer, radiator, refrigerator, rug, shelf, shoe, shower, shower dial, sink, sofa, speaker, stairs,
    statue, stool, stove, suitcase, table, telephone, toilet, towel, toy, trash can, tv, tv stand, vase,
    wardrobe, washing machine, window, window curtain]
