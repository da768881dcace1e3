# The docking site seen by the head-mounted camera during a session (local_station --site
# local_station/config/docking_site.yaml): the arm's end effector carries the black target with the
# four fiducials (the held laptop's place) along the simulated user's docking cycle, and the head
# looks at it from beside the arm. This file is the TEMPLATE: the tool frame's motion below is a
# placeholder that `local_station --site SITE --write-head-scene FILE` replaces with keyframes of
# the arm's forward kinematics, simulated ahead of time along the site's user path at the scene's
# fps (one shared trajectory and clock for what the head camera sees and what the arm does), in the
# site's robot frame. Frames as headcam_docking: world = robot base (z up); tool = end effector;
# fiducials = the target; hmd = the head camera (OpenCV optical frame).
name: headcam_session
fps: 60
num_frames: 60
seed: 23
depth_cameras: []
light: {direction: [0.2, 0.3, 1.0], ambient: 0.45, diffuse: 0.6, shadows: true}
noise: {sigma: 2.0, blur_sigma: 0.6}
background: [0.08, 0.08, 0.09]

frames:
  - {name: robot, parent: world}
  # The end effector; its axes are the remote world's (robot_from_world's rotation, Rz(-90 deg)).
  - name: tool
    parent: robot
    pose: {translation: [0.30, -0.10, -0.01], rpy_deg: [0, 0, -90]}
    motion: {type: static}  # @tool_motion (replaced by --write-head-scene)
  - {name: fiducials, parent: tool, pose: {translation: [0, 0, 0.04]}}
  # The user's other hand, sweeping over fiducial 1 now and then.
  - name: other_hand
    parent: fiducials
    pose: {translation: [0.23, -0.06, 0.05]}
    motion:
      type: sinusoid
      translation:
        - {amplitude: [0.12, 0.03, 0.0], frequency: 0.16, phase: [0, 1.0, 0]}

cameras:
  # The head camera, beside and above the arm, looking at the target from about 0.4 to 0.7 m.
  - name: hmd
    parent: robot
    width: 640
    height: 480
    fx: 600
    fy: 600
    cx: 318.5
    cy: 241.5
    distortion: [-0.12, 0.05, 0.0005, -0.0004, 0]
    antialias: 2
    motion:
      type: look_at
      seed: 5
      frame: fiducials
      eye: [0.22, -0.32, 0.36]
      up: [1, 0, 0]
      eye_motion:
        - {amplitude: [0.04, 0.05, 0.06], frequency: 0.125}
        - {amplitude: [0.02, 0.03, 0.01], frequency: 0.83}
        - {amplitude: [0.01, 0.01, 0.005], frequency: 1.9}
      target_motion:
        - {amplitude: [0.02, 0.015, 0.0], frequency: 0.7}
        - {amplitude: [0.01, 0.01, 0.0], frequency: 1.6}

objects:
  # The local table, level with the remote table top under the (virtual) dock: world z 0.69 is
  # robot z -0.18.
  - {name: table, id: 1, shape: box, size: [1.6, 1.2, 0.04], pose: {translation: [0.6, 0, -0.20]},
     texture: {type: noise, color: [0.45, 0.33, 0.22], color2: [0.62, 0.50, 0.36], scale: 0.03, seed: 2}}
  - {name: floor, id: 2, shape: quad, size: [8, 8], pose: {translation: [0, 0, -0.95]},
     texture: {type: checker, color: [0.4, 0.4, 0.42], color2: [0.3, 0.3, 0.32], scale: 0.4}}
  - {name: target, id: 10, frame: fiducials, shape: box, size: [0.22, 0.17, 0.005], pose: {translation: [0, 0, -0.0025]},
     texture: {type: solid, color: [0.03, 0.03, 0.03]}}
  # The robot's last link below the target (the overlay hides it).
  - {name: robot_link, id: 11, frame: tool, shape: cylinder, radius: 0.03, length: 0.15, pose: {translation: [0, 0, -0.075]},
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
