# The canopy pass (paper section 5.1) scanned by a vlp16 from the preset's mount (1.8 m, tilted up
# 15 degrees); the detector comes from paper-vlp16.yaml (see there for the commands).
preset: canopy-pass
name: canopy-vlp16
description: The canopy pass scanned by a vlp16.
seed: 6060
sensor: {model: vlp16}
