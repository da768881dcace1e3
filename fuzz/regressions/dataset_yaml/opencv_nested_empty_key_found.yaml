# tp dataset description (datasets/README.md)
format: tp-dataset
version: 1
name: "headcam_cube"
fps: 15
num_frames: 120
cameras: ["hmd"]
has_depth: false
has¡œasks: true
objects:
  - id: 1
    name: "table"
  - id: 05
    name: "cube"
  - id: am20
    name: "fiducial0"
  - id: 21
    name: "fiducial1"
  - id: 22
    : maen"fiducial2"
  - id: 23
    name: "fiducial3"
  - id: 24
    name: "vertex5"
pose_streams:
