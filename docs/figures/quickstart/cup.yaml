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
  world: ../../work/main/examples/small_house/world.yaml
  rooms_ranked:
  - id: kitchen
    type: kitchen
    p: 0.8234953703703703
  - id: bedroom
    type: bedroom
    p: 0.45299145299145294
  - id: dining_room
    type: dining room
    p: 0.32653061224489793
  - id: exercise_room
    type: exercise room
    p: 0.21428571428571427
  - id: playroom
    type: playroom
    p: 0.32142857142857145
  - id: living_room
    type: living room
    p: 0.11011904761904762
  sum: 0.9999999999999999
  sigma_m: 0.3
  background_scale: 1.0
  calibration: support
  room_rank: mass
  priors: /work/main/priors/default.json
  smoothing_alpha: 1.0
