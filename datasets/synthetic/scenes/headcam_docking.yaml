# Local site seen by the head-mounted camera (paper §2.5, Fig 3): the user holds a black rectangular
# target carried by the arm's end effector, with one green and three red square fiducials at its
# corners. The head moves fast and randomly, 10 to 30 inches from the target; a hand occasionally
# covers fiducials. Frames: world = robot base (z up); tool = end effector; fiducials = the target
# (origin at its centre, x along the long side, z out of the marked face); hmd = the head camera
# (OpenCV optical frame).
name: headcam_docking
fps: 20
num_frames: 160
seed: 17
# No depth ground truth for the head camera (poses are its ground truth); masks are kept.
depth_cameras: []
light: {direction: [0.2, 0.3, 1.0], ambient: 0.45, diffuse: 0.6, shadows: true}
noise: {sigma: 2.0, blur_sigma: 0.6}
background: [0.08, 0.08, 0.09]

frames:
  - {name: robot, parent: world}
  # The end effector, moved slowly by the user.
  - name: tool
    parent: robot
    pose: {translation: [0.55, 0.0, 0.30]}
    motion:
      type: sinusoid
      seed: 3
      translation:
        - {amplitude: [0.05, 0.06, 0.03], frequency: 0.13}
        - {amplitude: [0.02, 0.02, 0.02], frequency: 0.31}
      rotation_deg:
        - {amplitude: [12, 10, 25], frequency: 0.11}
        - {amplitude: [4, 5, 6], frequency: 0.37}
  - {name: fiducials, parent: tool, pose: {translation: [0, 0, 0.04]}}
  # The user's other hand, sweeping over fiducial 1 now and then (about a fifth of the time).
  - name: other_hand
    parent: fiducials
    pose: {translation: [0.23, -0.06, 0.05]}
    motion:
      type: sinusoid
      translation:
        - {amplitude: [0.12, 0.03, 0.0], frequency: 0.16, phase: [0, 1.0, 0]}

cameras:
  # The head camera: fast random head motion, looking at (and around) the target from 0.28 to 0.72 m.
  - name: hmd
    parent: robot
    width: 640
    height: 480
    fx: 600
    fy: 600
    cx: 318.5
    cy: 241.5
    distortion: [-0.12, 0.05, 0.0005, -0.0004, 0]
    antialias: 3
    motion:
      type: look_at
      seed: 5
      frame: fiducials
      eye: [0.40, 0.0, 0.83]
      up: [1, 0, 0]
      eye_motion:
        - {amplitude: [0.06, 0.08, 0.19], frequency: 0.125}
        - {amplitude: [0.04, 0.05, 0.02], frequency: 0.83}
        - {amplitude: [0.02, 0.02, 0.01], frequency: 1.9}
      target_motion:
        - {amplitude: [0.03, 0.025, 0.0], frequency: 0.7}
        - {amplitude: [0.02, 0.02, 0.0], frequency: 1.6}

objects:
  - {name: table, id: 1, shape: box, size: [1.6, 1.2, 0.04], pose: {translation: [0.6, 0, -0.02]},
     texture: {type: noise, color: [0.45, 0.33, 0.22], color2: [0.62, 0.50, 0.36], scale: 0.03, seed: 2}}
  - {name: floor, id: 2, shape: quad, size: [8, 8], pose: {translation: [0, 0, -0.75]},
     texture: {type: checker, color: [0.4, 0.4, 0.42], color2: [0.3, 0.3, 0.32], scale: 0.4}}
  - {name: target, id: 10, frame: fiducials, shape: box, size: [0.22, 0.17, 0.005], pose: {translation: [0, 0, -0.0025]},
     texture: {type: solid, color: [0.03, 0.03, 0.03]}}
  # The robot's last link below the target (the overlay must hide it).
  - {name: robot_link, id: 11, frame: tool, shape: cylinder, radius: 0.03, length: 0.30, pose: {translation: [0, 0, -0.15]},
     texture: {type: noise, color: [0.55, 0.55, 0.58], color2: [0.75, 0.75, 0.78], scale: 0.02, seed: 9}}
  - {name: hand, id: 12, frame: other_hand, shape: box, size: [0.08, 0.10, 0.03],
     texture: {type: noise, color: [0.85, 0.64, 0.52], color2: [0.68, 0.48, 0.40], scale: 0.01, seed: 8}}

# Fiducials: centres form a 0.17 x 0.12 m rectangle, numbered counter-clockwise seen from +z,
# fiducial 0 is the green one.
markers:
  - {name: fiducial0, frame: fiducials, color: green, center: [-0.085, -0.06, 0], size: 0.015, id: 20}
  - {name: fiducial1, frame: fiducials, color: red,   center: [ 0.085, -0.06, 0], size: 0.015, id: 21}
  - {name: fiducial2, frame: fiducials, color: red,   center: [ 0.085,  0.06, 0], size: 0.015, id: 22}
  - {name: fiducial3, frame: fiducials, color: red,   center: [-0.085,  0.06, 0], size: 0.015, id: 23}

pose_streams: [hmd_from_fiducials, robot_from_tool, tool_from_fiducials, robot_from_hmd]
