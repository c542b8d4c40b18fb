# The paper's scenes with the ground scanned (scene.ground: true), for ground removal and
# segmentation with ground: `skyscan protocol segmentation` and `skyscan protocol paper`.
preset: paper
name: paper-ground
description: The paper's scenes with the ground plane scanned.
scene:
  ground: true
groups:
  - name: scene
    scenario: static
    count: 100
