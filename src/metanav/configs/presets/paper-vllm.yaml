# The paper's setting with an open vision-language model served by vLLM (OpenAI-compatible API) in
# place of GPT-4o: same camera, loop, perception and budgets as presets/paper-gpt4o.yaml.
#
#   vllm serve Qwen/Qwen2.5-VL-7B-Instruct --port 8000 --max-model-len 32768 --limit-mm-per-prompt '{"image": 16}'
#
# No key is needed for a local server (reasoning.api_key_env names one if the server wants it).
# Another server or model:  reasoning.base_url=http://HOST:PORT/v1  reasoning.model=NAME  (the
# name the server reports at /v1/models). Ollama and llama.cpp's server work the same way.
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
  base_url: http://localhost:8000/v1
  model: Qwen/Qwen2.5-VL-7B-Instruct
  llm_model: ""
  api_key_env: VLLM_API_KEY
  image_size: 360
  # the frontier-scoring prompt carries up to this many 360x360 views; keep it within the server's
  # --limit-mm-per-prompt
  max_frontier_images: 12
  timeout_s: 120.0          # a local 7B model on one GPU is slower than GPT-4o under load
  cache_mode: read-write
  cache_path: outputs/cache/reasoning-vllm.sqlite
perception:
  backend: yolo-world-sam
  yolo_world_weights: weights/yolov8x-world.pt
  sam_weights: weights/sam_l.pt
  device: cuda
  min_confidence: 0.1
  vocabulary: [armchair, bathtub, bed, bench, bicycle, blanket, book, bookshelf, bottle, bowl, box, bucket,
    cabinet, candle, carpet, ceiling lamp, chair, chest of drawers, clock, closet, clothes, coffee table,
    computer, couch, counter, cup, curtain, cushion, desk, dining table, dishwasher, door, dresser,
    exercise equipment, fan, faucet, file cabinet, fireplace, flower, flower vase, fridge, guitar, hamper,
    hat, heater, island, kitchen cabinet, lamp, laptop, laundry basket, microwave, mirror, monitor,
    nightstand, ottoman, oven, painting, parapet, person, piano, picture, pillow, plant, plate, potted plant,
    printer, radiator, refrigerator, rug, shelf, shoe, shower, shower dial, sink, sofa, speaker, stairs,
    statue, stool, stove, suitcase, table, telephone, toilet, towel, toy, trash can, tv, tv stand, vase,
    wardrobe, washing machine, window, window curtain]
