# The paper preset scanned by a os128: trains the detector for canopy-os128.yaml. For `skyscan track`:
#   skyscan generate bench/configs/sensors/paper-os128.yaml --out data/paper-os128
#   skyscan generate bench/configs/sensors/canopy-os128.yaml --out data/canopy-os128
#   skyscan track data/canopy-os128 --methods rbnn-voxnet-kf rbnn-voxnet-corr --detector models/det-os128.pt --train data/paper-os128
preset: paper
name: paper-os128
description: The paper preset scanned by a os128 (the detector's training data for the canopy pass on it).
seed: 4040
sensor: {model: os128}
