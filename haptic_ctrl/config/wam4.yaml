# Barrett WAM, 4-DOF arm: kinematic and rigid-body dynamic parameters for tp::haptic::WamModel.
#
# Sources (copies under ../shared/datasets/barrett_wam4/, see its README.md):
#  [LB]  BarrettTechnology/libbarrett @ 109faf6066b3961426f95fd9748a028cef5fcf16, config/wam4.conf
#        - kinematics.moving[i]   : DH alpha_pi, a, d (theta offset absent = 0)
#        - kinematics.toolplate   : alpha_pi = 0, theta_pi = 0, a = 0, d = 0.36
#        - kinematics.world_to_base = identity (robot frame = DH frame 0)
#        - dynamics.moving[i]     : mass, com, I ("From inertial specifications Sept 2008")
#        - low_level.j2mp         : joint-to-motor-position transmission matrix
#  [URDF] jhu-lcsr/barrett_model @ b58cf4c0fbb0cd32fc0e8729f10a3d57d52715fc, models/components.urdf.xacro
#        - <limit lower upper> of base_yaw_joint, shoulder_pitch_joint, shoulder_yaw_joint, elbow_pitch_joint
#        - base height 0.346 m (world -> DH frame 0); NOT part of this model (robot frame = DH frame 0)
#
# DH convention: libbarrett uses standard (classic, Denavit-Hartenberg 1955 / Spong) DH, the transform
# from frame i-1 to frame i being  link_{i-1}_from_link_i = Rz(q_i + theta_offset_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
# Joint i turns about z_{i-1}. alpha is given here in radians (= alpha_pi * pi from [LB]).
#
# Link i's mass properties are attached to DH frame i (the frame at the distal end of link i):
# com = centre of mass in frame i (m); inertia = inertia tensor about the centre of mass, axes of
# frame i (kg m^2), row-major 3x3. This is how libbarrett's dynamics module reads them.
# Units: SI (m, rad, kg, kg m^2, m/s^2).

# Gravity in the robot (DH base) frame; libbarrett uses g = 9.81 m/s^2 along -z of the world, and
# world_to_base is the identity [LB kinematics.world_to_base].
gravity: [0.0, 0.0, -9.81]

joints:
  # [LB kinematics.moving[0]] "Base Yaw": alpha_pi = -0.5, a = 0, d = 0
  # [LB dynamics.moving[0]] "Link 1"; [URDF base_yaw_joint] limit +-2.6
  - name: base_yaw
    a: 0.0
    alpha: -1.5707963267948966
    d: 0.0
    theta_offset: 0.0
    q_min: -2.6
    q_max: 2.6
    mass: 10.7677
    com: [-4.43e-3, 121.89e-3, -0.66e-3]
    inertia: [134880.33e-6, -2130.41e-6, -124.85e-6,
              -2130.41e-6, 113283.69e-6, 685.55e-6,
              -124.85e-6, 685.55e-6, 90463.30e-6]
  # [LB kinematics.moving[1]] "Base Pitch": alpha_pi = 0.5, a = 0, d = 0
  # [LB dynamics.moving[1]] "Link 2"; [URDF shoulder_pitch_joint] limit +-1.985
  - name: shoulder_pitch
    a: 0.0
    alpha: 1.5707963267948966
    d: 0.0
    theta_offset: 0.0
    q_min: -1.985
    q_max: 1.985
    mass: 3.8749
    com: [-2.37e-3, 31.06e-3, 15.42e-3]
    inertia: [21409.58e-6, 271.72e-6, 24.61e-6,
              271.72e-6, 13778.75e-6, -1819.20e-6,
              24.61e-6, -1819.20e-6, 15589.06e-6]
  # [LB kinematics.moving[2]] "Twist": alpha_pi = -0.5, a = 0.045, d = 0.55
  # [LB dynamics.moving[2]] "Link 3"; [URDF shoulder_yaw_joint] limit +-2.8
  - name: shoulder_yaw
    a: 0.045
    alpha: -1.5707963267948966
    d: 0.55
    theta_offset: 0.0
    q_min: -2.8
    q_max: 2.8
    mass: 1.8023
    com: [-38.26e-3, 207.51e-3, 0.03e-3]
    inertia: [59110.77e-6, -2496.12e-6, 7.38e-6,
              -2496.12e-6, 3245.50e-6, -17.67e-6,
              7.38e-6, -17.67e-6, 59270.43e-6]
  # [LB kinematics.moving[3]] "Elbow": alpha_pi = 0.5, a = -0.045, d = 0
  # [LB dynamics.moving[3]] "Link 4"; [URDF elbow_pitch_joint] limit -0.9 .. PI
  - name: elbow_pitch
    a: -0.045
    alpha: 1.5707963267948966
    d: 0.0
    theta_offset: 0.0
    q_min: -0.9
    q_max: 3.1415926535897931
    mass: 1.0651
    com: [10.95e-3, -0.03e-3, 140.54e-3]
    inertia: [18485.77e-6, 2.19e-6, -1608.68e-6,
              2.19e-6, 18916.58e-6, 5.15e-6,
              -1608.68e-6, 5.15e-6, 1975.17e-6]

# [LB kinematics.toolplate]: alpha_pi = 0, theta_pi = 0, a = 0, d = 0.36, i.e. link4_from_tool is a pure
# translation of 0.36 m along z_4. Row-major 4x4. The tool plate carries no mass in [LB] ("# Tool?").
link4_from_tool: [1.0, 0.0, 0.0, 0.0,
                  0.0, 1.0, 0.0, 0.0,
                  0.0, 0.0, 1.0, 0.36,
                  0.0, 0.0, 0.0, 1.0]

# [LB low_level.j2mp]: motor positions = j2mp * joint positions (row-major 4x4). Joints 2 and 3 share a
# differential (cable) drive.
j2mp: [-42.0, 0.0, 0.0, 0.0,
       0.0, 28.25, -16.8155, 0.0,
       0.0, -28.25, -16.8155, 0.0,
       0.0, 0.0, 0.0, -18.0]
