# objsearch's default corpus (docs/corpus.md): 200 generated houses to tune on, 200 others and the
# example house (a real SLAM map) to report on. Generated houses are built from their seed when a
# command needs them; nothing here is tuned on `test`.
# `style: procthor` is stated: these are the houses of docs/results.md and of the shipped profile's
# meta.tuned_on, kept byte for byte although the generator's default style is now `home`
# (corpora/home.yaml: the calibrated corpus; docs/corpus.md, "Styles").
name: default
description: ProcTHOR-style houses of 1-8 rooms (objsearch world generate --style procthor) and the AWS small house
generator: {style: procthor, rooms: 1-8, size: 1.0, density: 1.0, targets: "cup,laptop,bowl,book,remote,bottle", per_target: 3}
splits:
  tune:
    - generate: {seed: 1001, count: 200}
  test:
    - generate: {seed: 2002, count: 200}
    - world: ../examples/small_house/world.yaml
      placements: ../examples/small_house/targets.yaml
