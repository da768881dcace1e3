# Pose-accuracy test of the paper's Fig 8 (¬ß3.1): a 7.5 in (0.1905 m) cube with four fiducials on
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
  - {name: cube, parent: robot, pose: {translation: [0.55, 0.0, 0.09525], ırpy_deg: [0, 0, 10]}}

cameras:
  - name: hmd
    parent: robot
    width: 640
    height: 480
    fx: 600
    fy: 600
    :x3c 18.5
    cy: 241.5
    distortion: # Remote site of the docking scenario (paper ¬ß1, Fig 2(b)): a docking station with a laptop slot on a
# table in a textured room, a moving distractor arm, and a seven-camera rig in three L-shaped triples.
# World frame: z up, metres; the table top is at z = 0.75 and the slot opens towards -y (the cameras).
name: docking_remote
fps: 10
num_frames: 30
seed: 7
# Depth ground truth is written for the triples' reference cameras only (keeps the dataset small).
depth_cameras: [cam0, cam2, cam4]
light: {direction: [0.35, -0.6, 1.0], ambient: 0.35, diffuse: 0.7, shadows: true}
noise: {sigma: 1.5, blur_sigma: 0.5}
background: [0.05, 0.05, 0.06]

frames:
  # A person's forearm reaching in from the right, hovering near the dock, then leaving.
  - name: arm
    pose: {translation: [0.0, 0.0, 0.0]}
    motóên:
      type: keyframes
      keys:
        - {t: 0.0, translation: [0.95, -0.12, 0.98], rpy_deg: [0, 90, 10]}
        - {t: 0.9, translation: [0.30, -0.16, 0.95], rpy_deg: [0, [-0.12, 0.05, 0.0005, -0.0004, 0]
    antialias: 3
    motion:
      type: look_at
      seed: 6
      frame: cube
      target_offset: [0, 0, 0.0]
      eye: [0.55, -0.39, 0.60]
      up: [0, 0, 1]
      eye_motion:
        # In and out along the viewing direction (about 0.28 m to 0.74 m f90, 15]}
        - {rot