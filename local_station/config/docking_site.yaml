# The docking site (local_station --site; format in local_station/site.h). Everything the station
# knows about where it is: nothing of this is compiled into the station. Relative paths are relative
# to this file's folder. Frames: world = the remote world frame (datasets/synthetic/scenes/
# docking_remote.yaml: dock at (0, 0.05, 0.75), its slot opening towards -y); robot = the WAM base.
format: tp_site/1
name: docking

# The ONE placement of the remote scene in the local workspace, for the haptics and the overlay:
# Rz(-90 deg), so that insertion (world +y) is robot +x, with the dock's front face 0.60 m ahead of
# the shoulder (the WAM's comfortable reach; the same values as sim::RobotFromStation, which the
# haptic simulations without a site use: local_station/site_test.cc ties the two).
robot_from_world: {translation: [0.70, 0.0, -0.87], rpy_deg: [0, 0, -90]}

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

# The head camera: a rendered sequence of this site (tp_synth headcam_session) whose end effector
# follows the simulated user's path below, on the session's clock (sync: session); its calibration
# is the dataset's rig unless `calibration: RIG.yaml` is given.
head_camera: {source: dataset, dataset: ../../out/demo/headcam_session, sync: session}

# The overlay: the part of the model drawn (world frame), the second eye's offset, the robot's
# last link to hide (a cylinder along the tool's -z).
overlay: {box_min: [-0.30, -0.15, 0.755], box_max: [0.30, 0.25, 0.95], eye_offset_m: 0.065,
          robot_hide: {radius: 0.03, length: 0.15}}

# The simulated user (replaced by a person on the real arm): the laptop centre's path in the world
# frame. Dock: front face y = -0.10; slot x in [-0.17, 0.17], z in [0.77, 0.805]; back wall's inner
# face y = 0.18. Laptop half sizes 0.15, 0.11, 0.0125: contact with the front at centre y = -0.21,
# with the back at y = 0.07; aligned with the slot at x = 0, z = 0.7875. The path is one docking
# cycle that ends where it started; the session repeats it for its whole duration.
simulated_user:
  # The remote surface the head-camera sequence's arm motion is simulated against
  # (--write-head-scene); the station itself feels only the received model.
  scene: ../../datasets/synthetic/scenes/docking_remote.yaml
  object: docking_station
  start: [0.10, -0.40, 0.86]
  waypoints:
    - {to: [0.10, -0.235, 0.86], s: 2.0, phase: approach}       # free space, 2.5 cm before the face
    - {to: [0.10, -0.195, 0.86], s: 1.0, phase: touch_front}    # hand 1.5 cm beyond the face
    - {to: [0.00, -0.195, 0.86], s: 2.0, phase: slide_face}     # sideways along the face, pressing
    - {to: [0.00, -0.195, 0.7875], s: 2.0, phase: align_slot}   # down the face until it drops in
    - {to: [0.00, 0.09, 0.7875], s: 3.0, phase: slide_in}       # into the slot
    - {to: [0.00, 0.09, 0.7875], s: 1.5, phase: touch_back}     # hand 2 cm beyond the back wall
    - {to: [0.00, -0.25, 0.7875], s: 2.5, phase: slide_out}     # out of the slot
    - {to: [0.10, -0.40, 0.86], s: 2.0, phase: return}          # back to the start
  max_force: 25.0
  # A person waits for the laptop: when it lags the hand's target by more than 3 cm (12 N of the
  # hand's 400 N/m) the hand's path slows, and at 5 cm (20 N) it stops until the laptop follows
  # (a remote person's hand in front of the slot, a catch on the received surface). Stopped, the
  # user jiggles the laptop up and down by 3 mm at 1 Hz (the slot leaves 5 mm above and below) to
  # free it from a lip; stopped for 6 s, the user gives up and lets go; the report says where.
  waits_for_tool: {lead_slow: 0.03, lead_stop: 0.05, give_up_after: 6.0, wiggle_m: 0.003}
  # Docked: the laptop's centre got past the slot entrance half (the slot runs from the front face
  # y = -0.10 to the back wall; centre at the back y = 0.07). Judged at the end of slide_in/touch_back.
  docked_when: {axis: y, above: 0.0}
