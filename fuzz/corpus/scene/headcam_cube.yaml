# Pose-accuracy test of the paper's Fig 8 (§3.1): a 7.5 in (0.1905 m) cube with four fiducials on
# its top vertices and a fifth marker on a lower vertex. The head camera keeps a roughly constant
# orientation and moves in and out from about 10 to 30 inches. Markers sit on the faces, inset by
# half their size so they lie wholly on the cube; their centres (the "vertices" of the test) are in
# the cube frame (origin at the cube's centre, z up).
name: headcam_cube
fps: 15
num_frames: 120
seed: 23
# No depth ground truth for the head camera (poses are its ground truth); masks are kept.
depth_cameras: []
light: {direction: [0.3, -0.4, 1.0], ambient: 0.45, diffuse: 0.6, shadows: true}
noise: {sigma: 2.0, blur_sigma: 0.6}
background: [0.08, 0.08, 0.09]

frames:
  - {name: robot, parent: world}
  - {name: cube, parent: robot, pose: {translation: [0.55, 0.0, 0.09525], rpy_deg: [0, 0, 10]}}

cameras:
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
      seed: 6
      frame: cube
      target_offset: [0, 0, 0.0]
      eye: [0.55, -0.39, 0.60]
      up: [0, 0, 1]
      eye_motion:
        # In and out along the viewing direction (about 0.28 m to 0.74 m from the top front edge).
        - {amplitude: [0.0, -0.17, 0.17], frequency: 0.125, phase: [0, 0, 0]}
        - {amplitude: [0.01, 0.01, 0.01], frequency: 1.3}
      target_motion:
        - {amplitude: [0.01, 0.01, 0.0], frequency: 0.9}

objects:
  - {name: table, id: 1, shape: box, size: [1.6, 1.2, 0.04], pose: {translation: [0.6, 0, -0.02]},
     texture: {type: noise, color: [0.45, 0.33, 0.22], color2: [0.62, 0.50, 0.36], scale: 0.03, seed: 2}}
  - {name: cube, id: 10, frame: cube, shape: box, size: [0.1905, 0.1905, 0.1905],
     texture: {type: solid, color: [0.04, 0.04, 0.04]}}

markers:
  - {name: fiducial0, frame: cube, color: green, center: [-0.08775, -0.08775, 0.09525], size: 0.015, id: 20}
  - {name: fiducial1, frame: cube, color: red,   center: [ 0.08775, -0.08775, 0.09525], size: 0.015, id: 21}
  - {name: fiducial2, frame: cube, color: red,   center: [ 0.08775,  0.08775, 0.09525], size: 0.015, id: 22}
  - {name: fiducial3, frame: cube, color: red,   center: [-0.08775,  0.08775, 0.09525], size: 0.015, id: 23}
  - {name: vertex5, frame: cube, color: blue, center: [-0.08775, -0.09525, -0.08775], normal: [0, -1, 0], size: 0.015, id: 24}

pose_streams: [hmd_from_cube, robot_from_hmd]
