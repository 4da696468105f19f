# objsearch probability map: p(target | cell), image order (row 0 = top), float64 in the .npy
image: cup.npy
resolution: 0.05
origin:
- -12.5
- -12.5
- 0.0
width: 500
height: 500
objsearch:
  kind: probability-map
  target: cup
  room: kitchen
  world: ../../../examples/small_house/world.yaml
  rooms_ranked:
  - id: kitchen
    type: kitchen
    p: 0.9545454545454546
  - id: bedroom
    type: bedroom
    p: 0.5
  - id: dining_room
    type: dining room
    p: 0.46539649590501153
    fallback: estimated as a mixture of living room 0.46, kitchen 0.39, bedroom 0.15,
      bathroom 0.00 by the rooms' composition (scene-objects:test654_scene_objects13.csv)
  - id: playroom
    type: playroom
    p: 0.45563823838220524
    fallback: estimated as a mixture of living room 0.46, kitchen 0.38, bedroom 0.15,
      bathroom 0.02 by the rooms' composition (scene-objects:test654_scene_objects13.csv)
  - id: living_room
    type: living room
    p: 0.045454545454545456
  - id: exercise_room
    type: exercise room
    p: 0.045454545454545456
    fallback: 'room type in no source: proxy ''living room'''
  sum: 1.0000000000000002
  sigma_m: 0.3
  background_scale: 1.0
  calibration: support
  priors: /work/main/priors/default.json
  smoothing_alpha: 1.0
