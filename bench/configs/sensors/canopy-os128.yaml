# The canopy pass (paper section 5.1) scanned by a os128 from the preset's mount (1.8 m, tilted up
# 15 degrees); the detector comes from paper-os128.yaml (see there for the commands).
preset: canopy-pass
name: canopy-os128
description: The canopy pass scanned by a os128.
seed: 6060
sensor: {model: os128}
