# The paper preset scanned by a vlp16: trains the detector for canopy-vlp16.yaml. For `skyscan track`:
#   skyscan generate bench/configs/sensors/paper-vlp16.yaml --out data/paper-vlp16
#   skyscan generate bench/configs/sensors/canopy-vlp16.yaml --out data/canopy-vlp16
#   skyscan track data/canopy-vlp16 --methods rbnn-voxnet-kf rbnn-voxnet-corr --detector models/det-vlp16.pt --train data/paper-vlp16
preset: paper
name: paper-vlp16
description: The paper preset scanned by a vlp16 (the detector's training data for the canopy pass on it).
seed: 4040
sensor: {model: vlp16}
