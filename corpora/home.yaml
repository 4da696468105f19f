# The calibrated corpus (docs/corpus.md, "Styles" and "House by house"): houses of the generator's
# `home` style, calibrated to the real houses of corpora/real.yaml's tune split and to published
# room sizes: seven room types, corridors, partition walls, about half the targets out of view of
# their room's entrance. Its own series (3001 to tune, 4002 to report), so that no key names a
# house of corpora/default.yaml (whose procthor-style houses the shipped profile was tuned on).
name: home
description: Calibrated houses of 1-8 rooms (objsearch world generate --style home) and the AWS small house
generator: {style: home, rooms: 1-8, size: 1.0, density: 1.0, targets: "cup,laptop,bowl,book,remote,bottle", per_target: 3}
splits:
  tune:
    - generate: {seed: 3001, count: 200}
  test:
    - generate: {seed: 4002, count: 200}
    - world: ../examples/small_house/world.yaml
      placements: ../examples/small_house/targets.yaml
