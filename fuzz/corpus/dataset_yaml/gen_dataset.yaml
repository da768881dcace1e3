# tp dataset description (datasets/README.md)
format: tp-dataset
version: 1
name: "fuzz"
fps: 30
num_frames: 3
cameras: ["cam0", "cam1"]
has_depth: true
has_masks: false
objects:
  - id: 1
    name: "dock"
  - id: 2
    name: "laptop"
pose_streams: ["world_from_laptop"]
description: "seed for the dataset.yaml fuzzer"
