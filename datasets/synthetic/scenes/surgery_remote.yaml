# Remote site of the surgical scenario (issue 16 part 2): a patient lying on an operating table, the
# head (the real head CT's skin surface) face up on a headrest, the body under a drape, seen by the
# seven-camera rig of docking_remote; the head turns slowly by 4 degrees about the vertical axis.
# World frame: z up, metres; the table top is at z = 0.75, the cameras look along +y.
#
# The skin mesh is not in the repository (the CT is third-party data, GPL-2, in ../shared/datasets
# or from scripts/get_ct.sh): scripts/surgery_scene.sh BUILD OUT runs tp_anatomy into
# OUT/surgery_anatomy/ and copies this file to OUT/surgery_remote.yaml, where the relative path
# below (resolved against the scene file's folder) finds it. Loading this file where it lies fails
# with "objects[..].file: .../surgery_anatomy/skin.ply: mesh file not found".
#
# Ground truth of the CT placement: world_from_ct(t) = world_from_head(t) * head_from_ct, with
# head_from_ct the skin object's `pose` below (CT +y, anterior, to world +z: face up; CT +z,
# superior, to world +x: the crown towards +x; CT +x to world +y; the CT point (0.123, 0.122,
# 0.080) m, the middle of the skin's bounds, at the head frame's origin) and world_from_head the
# `head` frame's motion. The back of the head (CT y = 0.011 m) rests on the headrest top, z = 0.78.
name: surgery_remote
fps: 10
num_frames: 16
seed: 16
depth_cameras: [cam0, cam2, cam4]
light: {direction: [0.35, -0.6, 1.0], ambient: 0.35, diffuse: 0.7, shadows: true}
noise: {sigma: 1.5, blur_sigma: 0.5}
background: [0.05, 0.05, 0.06]

frames:
  # Still for frames 0-4 (tp_acquire learns the background from the first 5 frame sets), then a
  # 4 degree turn about the vertical axis through the middle of the head from 0.5 s to 1.2 s.
  - name: head
    pose: {translation: [0.0, 0.05, 0.891]}
    motion:
      type: keyframes
      keys:
        - {t: 0.0, rpy_deg: [0, 0, 0]}
        - {t: 0.5, rpy_deg: [0, 0, 0]}
        - {t: 1.2, rpy_deg: [0, 0, 4]}

objects:
  - {name: floor, id: 1, shape: quad, size: [6, 6], pose: {translation: [0, 0, 0]},
     texture: {type: checker, color: [0.55, 0.52, 0.48], color2: [0.35, 0.33, 0.30], scale: 0.3}}
  - {name: back_wall, id: 2, shape: quad, size: [6, 3], pose: {translation: [0, 1.4, 1.5], rpy_deg: [90, 0, 0]},
     texture: {type: brick, color: [0.70, 0.42, 0.30], color2: [0.80, 0.78, 0.72], scale: 0.22, seed: 3}}
  - {name: left_wall, id: 3, shape: quad, size: [6, 3], pose: {translation: [-1.8, 0, 1.5], rpy_deg: [90, 0, 90]},
     texture: {type: noise, color: [0.30, 0.45, 0.60], color2: [0.85, 0.85, 0.80], scale: 0.08, seed: 11}}
  - {name: right_wall, id: 4, shape: quad, size: [6, 3], pose: {translation: [1.8, 0, 1.5], rpy_deg: [90, 0, -90]},
     texture: {type: noise, color: [0.55, 0.60, 0.35], color2: [0.90, 0.88, 0.82], scale: 0.08, seed: 12}}
  # Operating table (top at z = 0.75) on a pedestal.
  - {name: table, id: 5, shape: box, size: [2.0, 0.6, 0.04], pose: {translation: [-0.4, 0.05, 0.73]},
     texture: {type: noise, color: [0.25, 0.32, 0.38], color2: [0.55, 0.62, 0.68], scale: 0.03, seed: 51}}
  - {name: pedestal, id: 6, shape: box, size: [0.3, 0.3, 0.71], pose: {translation: [-0.4, 0.05, 0.355]},
     texture: {type: solid, color: [0.3, 0.3, 0.32]}}
  # Headrest under the back of the head (top at z = 0.78).
  - {name: headrest, id: 7, shape: box, size: [0.24, 0.26, 0.03], pose: {translation: [0.0, 0.05, 0.765]},
     texture: {type: noise, color: [0.15, 0.20, 0.30], color2: [0.45, 0.50, 0.60], scale: 0.012, seed: 52}}
  # The drape over the body, up to the CT's lower end (CT z = 0: the volume stops at the nose), so
  # that no camera sees into the open end of the skin surface; its +x face lies 12 mm inside the
  # cut, which the 4 degree turn moves by at most 7 mm.
  - {name: drape, id: 8, shape: box, size: [0.83, 0.5, 0.25], pose: {translation: [-0.483, 0.05, 0.875]},
     texture: {type: noise, color: [0.20, 0.45, 0.45], color2: [0.45, 0.70, 0.68], scale: 0.02, seed: 53}}
  # The patient's head: the CT skin surface (tp_anatomy's skin.ply, CT frame, metres), skin tones.
  - {name: skin, id: 30, frame: head, shape: mesh, file: surgery_anatomy/skin.ply,
     pose: {matrix: [0, 0, 1, -0.080,
                     1, 0, 0, -0.123,
                     0, 1, 0, -0.122]},
     texture: {type: noise, color: [0.86, 0.66, 0.55], color2: [0.58, 0.40, 0.32], scale: 0.008, seed: 61}}

# The rig of docking_remote (eyes, intrinsics, distortion), aimed at the middle of the head.
cameras:
  - {name: cam0, width: 640, height: 480, fx: 620, fy: 620, cx: 321.2, cy: 238.4, distortion: [-0.06, 0.02, 0.0004, -0.0003, 0],
     pose: {eye: [-0.2672, -0.9136, 1.10], target: [0, 0.05, 0.891]}, antialias: 2}
  - {name: cam1, width: 640, height: 480, fx: 618, fy: 619, cx: 318.7, cy: 241.0, distortion: [-0.05, 0.015, -0.0002, 0.0002, 0],
     pose: {eye: [-0.2672, -0.9136, 1.25], target: [0, 0.05, 0.891]}, antialias: 2}
  - {name: cam2, width: 640, height: 480, fx: 622, fy: 621, cx: 320.5, cy: 239.9, distortion: [-0.07, 0.025, 0.0001, 0.0003, 0],
     pose: {eye: [-0.0906, -0.9459, 1.10], target: [0, 0.05, 0.891]}, antialias: 2}
  - {name: cam3, width: 640, height: 480, fx: 619, fy: 620, cx: 319.1, cy: 240.6, distortion: [-0.055, 0.02, 0.0003, 0.0, 0],
     pose: {eye: [-0.0906, -0.9459, 1.25], target: [0, 0.05, 0.891]}, antialias: 2}
  - {name: cam4, width: 640, height: 480, fx: 621, fy: 620, cx: 322.0, cy: 237.8, distortion: [-0.065, 0.022, -0.0003, -0.0001, 0],
     pose: {eye: [0.0906, -0.9459, 1.10], target: [0, 0.05, 0.891]}, antialias: 2}
  - {name: cam5, width: 640, height: 480, fx: 620, fy: 622, cx: 318.2, cy: 239.2, distortion: [-0.06, 0.018, 0.0002, 0.0002, 0],
     pose: {eye: [0.0906, -0.9459, 1.25], target: [0, 0.05, 0.891]}, antialias: 2}
  - {name: cam6, width: 640, height: 480, fx: 620, fy: 620, cx: 320.0, cy: 240.0, distortion: [-0.06, 0.02, 0.0, 0.0, 0],
     pose: {eye: [0.2672, -0.9136, 1.10], target: [0, 0.05, 0.891]}, antialias: 2}

triples:
  - {name: t0, reference: cam0, partners: [cam2, cam1]}
  - {name: t1, reference: cam2, partners: [cam4, cam3]}
  - {name: t2, reference: cam4, partners: [cam6, cam5]}
