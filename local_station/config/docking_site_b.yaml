# The second user's site of the docking scenario (issue 19 part 4: a shared task): another local
# station with its own WAM, placed differently in its own workspace, on the same remote scene. Its
# user does not dock: they hold their laptop in front of the slot, blocking it, until the first
# user's laptop (local_station/config/docking_site.yaml) has come down onto it, then move it away.
# Format in local_station/site.h; nothing of this is compiled into the station. Relative paths are
# relative to this file's folder. Frames: world = the remote world frame (datasets/synthetic/scenes/
# docking_remote.yaml: dock at (0, 0.05, 0.75), its slot opening towards -y); robot = the WAM base.
format: tp_site/1
name: docking_b

# The ONE placement of the remote scene in this station's workspace: as the first site's, but
# 5 cm further away and 10 cm to the arm's right (the poses it publishes go through it into the
# shared world frame, transport/user_state.h, so the two stations' placements need not agree).
robot_from_world: {translation: [0.75, -0.10, -0.87], rpy_deg: [0, 0, -90]}

# What the model covers (world frame): the dock, the space in front of and above it; the table top
# (z = 0.75), the mug and the book, the floor and the walls stay out.
workspace: {min: [-0.36, -0.55, 0.762], max: [0.36, 0.30, 1.10]}

# Contact regions and their gains (paper Table 2).
contact: ../../haptic_ctrl/config/contact.yaml

# The arm. compensation: identified on the arm (tp_eval_haptics identify --out FILE); the
# simulator's true parameters are never read by the controller.
device:
  type: simulated_wam
  wam: ../../haptic_ctrl/config/wam4.yaml
  compensation: ../../haptic_ctrl/config/wam_identified.yaml
  rate_hz: 1000

# The same end effector and fiducial target as the first site.
hand_eye: docking_hand_eye.yaml

# The held laptop: a box centred on the tool point (the contact's probe), axes as the world's
# (the 4-DOF arm has no wrist: the contact renders translation only).
held_object: {size: [0.30, 0.22, 0.025], tool_from_object: {translation: [0, 0, 0]}}

# Contact with the other users' laptops (moving obstacles, haptic_ctrl/moving_obstacles.h): Table
# 2's L level. Measured in the demo's shared task (2026-12-17): at M (1200 N/m, 5 N s/m) the
# coupling is stable at 0 and 10 ms of one-way user-state delay but at 50 ms falls into a limit
# cycle between 0 and the 15 N cap; at L it stays stable (the laptops interpenetrate about 16 mm
# under the 8 N of one resting on the other, which the second site's block height allows for).
other_users: {stiffness: 500.0, damping: 2.0}

# The fiducial target on the end effector: centres in its frame, tracker order (0 green, then
# counter-clockwise seen from +z).
target:
  fiducials: [[-0.085, -0.06, 0], [0.085, -0.06, 0], [0.085, 0.06, 0], [-0.085, 0.06, 0]]

# No head camera at this site: no vision loop and no overlay (the first site has them).
head_camera: {source: none}

# The overlay: the part of the model drawn (world frame), the second eye's offset, the robot's
# last link to hide (a cylinder along the tool's -z).
overlay: {box_min: [-0.30, -0.15, 0.755], box_max: [0.30, 0.25, 0.95], eye_offset_m: 0.065,
          robot_hide: {radius: 0.03, length: 0.15}}

# The simulated user: their laptop's centre in the world frame. The dock's slot opens at the front
# face y = -0.10 between x in [-0.17, 0.17], z in [0.77, 0.805]; the laptops are 0.30 x 0.22 x
# 0.025 m. This user brings their laptop low (z = 0.80) in front of the slot (centre y = -0.235:
# 2.5 cm off the face; x = 0), under the first user's path, and raises it to z = 0.835 (its top
# 4.25 cm above the slot's, level with the first laptop's bottom as that one slides along the face
# at z = 0.86). The first laptop comes down the face at y = -0.21 in its align_slot phase (5 to 7 s
# of its cycle) and rests on it: at z = 0.86 for rigid laptops, about 0.824 with this user's hand
# yielding 2 cm and 16 mm of contact depth at Table 2's L (above), still above the slot, so the
# first user is stopped there. This user holds it until 9.5 s, then moves it aside (x = -0.34: clear
# of the first laptop's x in [-0.15, 0.15]) and back to the start; the first laptop then comes down
# into the slot. One cycle is 18 s: the first user's 16 s plus about the time they wait on this
# laptop, so that the two stay roughly in step over the session.
simulated_user:
  scene: ../../datasets/synthetic/scenes/docking_remote.yaml
  object: docking_station
  task: path
  start: [-0.32, -0.42, 0.80]
  waypoints:
    - {to: [-0.32, -0.42, 0.80], s: 1.0, phase: wait}
    - {to: [0.00, -0.235, 0.80], s: 1.5, phase: under_path}      # low, under the first user's path
    - {to: [0.00, -0.235, 0.835], s: 1.5, phase: block_slot}     # raised in front of the slot
    - {to: [0.00, -0.235, 0.835], s: 5.5, phase: hold_block}     # the first laptop lands on it
    - {to: [-0.34, -0.235, 0.835], s: 1.5, phase: move_aside}    # out of the first user's way
    - {to: [-0.32, -0.42, 0.80], s: 2.0, phase: return}
    - {to: [-0.32, -0.42, 0.80], s: 5.0, phase: rest}
  max_force: 25.0
  waits_for_tool: {lead_slow: 0.03, lead_stop: 0.05, give_up_after: 6.0, wiggle_m: 0.0}
