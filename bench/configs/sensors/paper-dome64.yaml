# The paper preset scanned by a dome64: trains the detector for canopy-dome64.yaml. For `skyscan track`:
#   skyscan generate bench/configs/sensors/paper-dome64.yaml --out data/paper-dome64
#   skyscan generate bench/configs/sensors/canopy-dome64.yaml --out data/canopy-dome64
#   skyscan track data/canopy-dome64 --methods rbnn-voxnet-kf rbnn-voxnet-corr --detector models/det-dome64.pt --train data/paper-dome64
preset: paper
name: paper-dome64
description: The paper preset scanned by a dome64 (the detector's training data for the canopy pass on it).
seed: 4040
sensor: {model: dome64}
