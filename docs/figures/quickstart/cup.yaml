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
  room: dining_room
  world: ../../../examples/small_house/world.yaml
  rooms_ranked:
  - id: dining_room
    type: dining room
    p: 0.9545454545454546
    fallback: 'room type in no source: proxy ''kitchen'''
  - id: kitchen
    type: kitchen
    p: 0.9545454545454546
  - id: bedroom
    type: bedroom
    p: 0.5
  - id: playroom
    type: playroom
    p: 0.5
    fallback: 'room type in no source: proxy ''bedroom'''
  - id: living_room
    type: living room
    p: 0.045454545454545456
  - id: exercise_room
    type: exercise room
    p: 0.045454545454545456
    fallback: 'room type in no source: proxy ''living room'''
  sum: 1.0
  sigma_m: 0.3
  background_scale: 1.0
  calibration: support
  priors: /work/wt14/priors/default.json
  smoothing_alpha: 1.0
