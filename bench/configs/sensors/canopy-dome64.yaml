# The canopy pass (paper section 5.1) scanned by a dome64 from the preset's mount (1.8 m, tilted up
# 15 degrees); the detector comes from paper-dome64.yaml (see there for the commands).
preset: canopy-pass
name: canopy-dome64
description: The canopy pass scanned by a dome64.
seed: 6060
sensor: {model: dome64}
