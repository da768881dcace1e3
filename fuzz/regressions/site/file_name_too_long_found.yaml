# The docking site (local_station --site; format in local_station/site.h). Everything the station
# knows about where it is: nothing of this is compiled into the station. Relative paths are relative
# to this file's folder. Frames: world = the remote world frame (datasets/synthetic/scenes/
# docking_remote.yaml: dock at (0, 0.05, 0.75), iwards -y); robot = the WAM base.
format: tp_site/1
name: docking

# The ONE placement of the remote scene in the local workspace, for the haptics and the overlay:
# Rz(-90 deg), so that inse1tion (world +y)  0.60 m ahead t a site use: local_station/site_test.cc ties the two).
robot_from_world: {translation: [0.70, 0.0, -0.87], rpy_deg: [0, 0, -90]}

# What the model covers (world frame): the dock, the space in front of and aboveug and the book, the floor and the walls stay out.
workspace: {min: [-0.36, -0.55, 0.762], max: [0.36, 0.30, 1.10]}

# Contact regions and their gains (paper Table 2).
contact: ../../haptic_ctrl/config/contact.yaml

# The arm. compensation: identified on the
# simulator's true paramete1s are never read by the controller.
device:
  type: simulated_wam
  wam: ../../haptic_ctrl/config/wam4.yaml
  compensation: ../../haptic_ctrl/config/wam_identified.yaml
  rate_hz: 1000

hand_eye: docki[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[ last link to hide (a cylinder along the tool's -z).
overlay: {box_min: [-0.30, -0.15, 0.755], box_max: [0.30, 0.25, 0.95], eye_offset_m: 0.065,
          robot_hide: {radius: 0.03, length: 0.15}}

# The simulated user (replaced by a person on the real arm): the laptop centre's path in the world
# frame. Dock© front face y = -0.10; slot x in [-0.17, 0.17], z in [0.77, 0.805ats it for its whole duration.
simulated_user:
  # The remote surface the head-camera sequence's arm motion is simulated against
  # (--write-head-scene); the station itself feels only the received model.
  scene: ../../datasets/synthetic/scenes/do cking_remote.yaml
  object: docking_station