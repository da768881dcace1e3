# Remote site of the docking scenario (paper §1, Fig 2(b)): a docking station with a laptop slot on a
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
    motion:
      type: keyframes
      keys:
        - {t: 0.0, translation: [0.95, -0.12, 0.98], rpy_deg: [0, 90, 10]}
        - {t: 0.9, translation: [0.30, -0.16, 0.95], rpy_deg: [0, 90, 15]}
        - {t: 1.6, translation: [0.10, -0.22, 0.97], rpy_deg: [0, 85, 25]}
        - {t: 2.4, translation: [0.35, -0.14, 1.02], rpy_deg: [0, 95, 5]}
        - {t: 3.0, translation: [0.95, -0.10, 1.00], rpy_deg: [0, 90, 0]}

objects:
  - {name: floor, id: 1, shape: quad, size: [6, 6], pose: {translation: [0, 0, 0]},
     texture: {type: checker, color: [0.55, 0.52, 0.48], color2: [0.35, 0.33, 0.30], scale: 0.3}}
  - {name: back_wall, id: 2, shape: quad, size: [6, 3], pose: {translation: [0, 1.4, 1.5], rpy_deg: [90, 0, 0]},
     texture: {type: brick, color: [0.70, 0.42, 0.30], color2: [0.80, 0.78, 0.72], scale: 0.22, seed: 3}}
  - {name: left_wall, id: 3, shape: quad, size: [6, 3], pose: {translation: [-1.8, 0, 1.5], rpy_deg: [90, 0, 90]},
     texture: {type: noise, color: [0.30, 0.45, 0.60], color2: [0.85, 0.85, 0.80], scale: 0.08, seed: 11}}
  - {name: right_wall, id: 4, shape: quad, size: [6, 3], pose: {translation: [1.8, 0, 1.5], rpy_deg: [90, 0, -90]},
     texture: {type: noise, color: [0.55, 0.60, 0.35], color2: [0.90, 0.88, 0.82], scale: 0.08, seed: 12}}
  - {name: table, id: 5, shape: box, size: [1.6, 1.0, 0.04], pose: {translation: [0, 0.2, 0.73]},
     texture: {type: wood, color: [0.55, 0.36, 0.20], color2: [0.75, 0.55, 0.33], scale: 0.04, seed: 5}}
  - {name: table_leg_fl, id: 6, shape: box, size: [0.05, 0.05, 0.71], pose: {translation: [-0.75, -0.25, 0.355]},
     texture: {type: solid, color: [0.25, 0.2, 0.15]}}
  - {name: table_leg_fr, id: 7, shape: box, size: [0.05, 0.05, 0.71], pose: {translation: [0.75, -0.25, 0.355]},
     texture: {type: solid, color: [0.25, 0.2, 0.15]}}
  # The docking station: outer width (x) x depth (y) x height (z); slot opening width x height, at the
  # front (-y), its floor one wall thickness above the base. Origin at the bottom centre.
  - {name: docking_station, id: 10, shape: dock, outer: [0.40, 0.30, 0.12], slot: [0.34, 0.035], wall: 0.02,
     pose: {translation: [0, 0.05, 0.75]},
     texture: {type: noise, color: [0.15, 0.18, 0.25], color2: [0.70, 0.72, 0.78], scale: 0.015, seed: 21}}
  - {name: mug, id: 11, shape: cylinder, radius: 0.04, length: 0.10, pose: {translation: [-0.42, 0.15, 0.80]},
     texture: {type: checker, color: [0.85, 0.85, 0.80], color2: [0.20, 0.35, 0.70], scale: 0.02}}
  - {name: book, id: 12, shape: box, size: [0.22, 0.16, 0.04], pose: {translation: [0.45, 0.30, 0.77], rpy_deg: [0, 0, 20]},
     texture: {type: noise, color: [0.65, 0.15, 0.12], color2: [0.95, 0.85, 0.60], scale: 0.02, seed: 31}}
  # Distractor: forearm (cylinder along the arm frame's z), sleeved upper arm and hand.
  - {name: forearm, id: 20, frame: arm, shape: cylinder, radius: 0.04, length: 0.40, pose: {translation: [0, 0, 0.20]},
     texture: {type: noise, color: [0.80, 0.60, 0.50], color2: [0.60, 0.42, 0.35], scale: 0.01, seed: 41}}
  - {name: upper_arm, id: 22, frame: arm, shape: cylinder, radius: 0.05, length: 0.35, pose: {translation: [0, 0.02, 0.56]},
     texture: {type: noise, color: [0.20, 0.30, 0.55], color2: [0.35, 0.45, 0.70], scale: 0.02, seed: 43}}
  - {name: hand, id: 21, frame: arm, shape: box, size: [0.04, 0.09, 0.10], pose: {translation: [0, 0, -0.05]},
     texture: {type: noise, color: [0.85, 0.65, 0.55], color2: [0.65, 0.45, 0.38], scale: 0.01, seed: 42}}

# Seven cameras on an arc 1.0 m from the dock: a lower row cam0 cam2 cam4 cam6 (0.18 m apart) and an
# upper row cam1 cam3 cam5, 0.15 m above cam0 cam2 cam4. Each triple: a reference camera, its right
# neighbour (horizontal baseline) and the camera above it (vertical baseline): the L-shape of Fig 2(b).
cameras:
  - {name: cam0, width: 640, height: 480, fx: 620, fy: 620, cx: 321.2, cy: 238.4, distortion: [-0.06, 0.02, 0.0004, -0.0003, 0],
     pose: {eye: [-0.2672, -0.9136, 1.10], target: [0, 0.05, 0.81]}, antialias: 2}
  - {name: cam1, width: 640, height: 480, fx: 618, fy: 619, cx: 318.7, cy: 241.0, distortion: [-0.05, 0.015, -0.0002, 0.0002, 0],
     pose: {eye: [-0.2672, -0.9136, 1.25], target: [0, 0.05, 0.81]}, antialias: 2}
  - {name: cam2, width: 640, height: 480, fx: 622, fy: 621, cx: 320.5, cy: 239.9, distortion: [-0.07, 0.025, 0.0001, 0.0003, 0],
     pose: {eye: [-0.0906, -0.9459, 1.10], target: [0, 0.05, 0.81]}, antialias: 2}
  - {name: cam3, width: 640, height: 480, fx: 619, fy: 620, cx: 319.1, cy: 240.6, distortion: [-0.055, 0.02, 0.0003, 0.0, 0],
     pose: {eye: [-0.0906, -0.9459, 1.25], target: [0, 0.05, 0.81]}, antialias: 2}
  - {name: cam4, width: 640, height: 480, fx: 621, fy: 620, cx: 322.0, cy: 237.8, distortion: [-0.065, 0.022, -0.0003, -0.0001, 0],
     pose: {eye: [0.0906, -0.9459, 1.10], target: [0, 0.05, 0.81]}, antialias: 2}
  - {name: cam5, width: 640, height: 480, fx: 620, fy: 622, cx: 318.2, cy: 239.2, distortion: [-0.06, 0.018, 0.0002, 0.0002, 0],
     pose: {eye: [0.0906, -0.9459, 1.25], target: [0, 0.05, 0.81]}, antialias: 2}
  - {name: cam6, width: 640, height: 480, fx: 620, fy: 620, cx: 320.0, cy: 240.0, distortion: [-0.06, 0.02, 0.0, 0.0, 0],
     pose: {eye: [0.2672, -0.9136, 1.10], target: [0, 0.05, 0.81]}, antialias: 2}

triples:
  - {name: t0, reference: cam0, partners: [cam2, cam1]}
  - {name: t1, reference: cam2, partners: [cam4, cam3]}
  - {name: t2, reference: cam4, partners: [cam6, cam5]}
