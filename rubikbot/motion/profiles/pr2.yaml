# Robot profile: the PR2 of the paper (a two-armed robot that solves the cube in front of its chest).
# World frame: +x forward (away from the robot), +y to the robot's left, +z up.
# A heading is the direction a gripper POINTS while it approaches the cube (it comes from -heading).
name: pr2
description: >-
  Willow Garage PR2 with parallel-jaw grippers and fingertip pre-touch sensors, calibrated so that the
  paper's finite-state-machine planner takes about 34 motions and 7-8 minutes per 20 face turns.

arms:
  left:
    # the left arm cannot cross to the robot's right side to point back toward +y
    headings: ["+x", "-x", "-y", "+z", "-z"]
  right:
    headings: ["+x", "-x", "+y", "+z", "-z"]

rules:
  sole_hold_depths: [2]        # one closed gripper alone may hold the cube only this deep
  turner:                      # the gripper that turns a face: points into it, pads at its centre
    depth: 1
    span: C
  turn_angles: [90, -90, 180]  # wrist rolls allowed for a face turn (degrees about the heading)
  reorient_angles: [90, -90, 180]
  reorient_spans: [C]          # the wrist axis must pass through the cube's centre to roll it in place

# The robot's state when a plan starts: the cube in the start orientation (U up, F toward the robot),
# picked up by one gripper, the other at home.
start:
  orientation: UF
  left: "-y/r0/d2/C"
  right: away

# Seconds per primitive arm move.
durations:
  transit_s: 2.3       # home pose <-> pre-grasp pose near the cube
  reposition_s: 1.9    # pre-grasp <-> another pre-grasp
  approach_s: 1.7      # pre-grasp -> contact pose (open)
  retreat_s: 1.4       # contact pose -> pre-grasp
  close_s: 1.1
  open_s: 0.9
  roll_90_s: 2.0       # wrist roll of 90 degrees (turn or reorient)
  roll_180_s: 3.2
  pretouch_s: 1.5      # fingertip pre-touch scan at the pre-grasp pose

# The paper's state machine (planner "fsm"): which arm holds for which faces, with which grasps
# (Fig. 2: three grasp points for the holding fingers).
fsm:
  left:
    faces: FBR
    grasps: ["-y/r0/d2/LC", "-y/r0/d2/C", "-y/r0/d2/CR"]
  right:
    faces: UDL
    grasps: ["+y/r1/d2/LC", "+y/r1/d2/C", "+y/r1/d2/CR"]

# Error model of the PR2 (rubikbot.sensing.errors; parameters and their reasons: docs/sensing.md).
# Millimetres and degrees. Sigmas are standard deviations of zero-mean Gaussians.
error_model:
  cubie_mm: 19.0               # a standard 57 mm cube
  pad_mm: 12.0                 # contact patch of a fingertip pad along the approach direction
  initial:                     # belief error after pick-up and camera inspection, per axis
    position_mm: 1.0
    rotation_deg: 1.0
  actuation:
    transit_mm: 1.0            # PR2 end-effector error after a transit to a pre-grasp pose, per axis
    approach_mm: 0.3           # added by the short straight approach from pre-grasp to contact
    roll_deg: 1.0              # wrist roll error of a turn or reorientation
  # Every disturbance of the holder (a turn, a handoff, a regrasp, a reorientation) is a step of a
  # random walk of the cube's true pose away from the believed one. Sigmas per axis of the holder's
  # frame [h, p, t].
  slip:                        # the cube slides / pivots in the holder's pads (changes the grip)
    turn:     {position_mm: [0.15, 0.02, 0.08], rotation_deg: [0.1, 0.3, 0.1]}
    handoff:  {position_mm: [0.2, 0.02, 0.1], rotation_deg: [0.1, 0.4, 0.1]}
    regrasp:  {position_mm: [0.2, 0.02, 0.1], rotation_deg: [0.1, 0.4, 0.1]}
    reorient: {position_mm: [0.15, 0.02, 0.08], rotation_deg: [0.1, 0.3, 0.1]}
  drift:                       # the holder's compliant arm gives and does not come back exactly
    turn:     {position_mm: 0.3, rotation_deg: 0.3}
    handoff:  {position_mm: 0.3, rotation_deg: 0.3}
    regrasp:  {position_mm: 0.3, rotation_deg: 0.3}
    reorient: {position_mm: 0.3, rotation_deg: 0.3}
  tolerance:
    layer_mm: 3.5              # (cubie - pad) / 2: a depth-1 pad beyond this grips two layers or the rim
    hold_mm: 7.0               # a depth-2 holding pad this much too shallow loses the cube
    turn_deg: 8.0              # corner cutting: a crossing layer misaligned more than this jams a turn
  sensor:                      # fingertip optical time-of-flight pre-touch sensors
    range_mm: [2.0, 60.0]
    noise_mm: 1.0

# Pre-touch scan geometry (rubikbot.sensing.pretouch). Gripper frame (h, p, t) at the grasp pose, mm;
# beams of the finger at +p (the finger at -p carries the mirror image). Fingers open to 80 mm.
pretouch:
  beams:
    - {origin: [4.0, 40.0, 6.0], direction: [0.0, -1.0, 0.0]}      # inward, at the fingertip
    - {origin: [4.0, 40.0, -6.0], direction: [0.0, -1.0, 0.0]}
    - {origin: [8.0, 40.0, 6.0], direction: [0.574, -0.819, 0.0]}  # forward, 55 deg inward
    - {origin: [8.0, 40.0, -6.0], direction: [0.574, -0.819, 0.0]}
  scan_mm: [-48.0, -4.0]       # the gripper pauses at `samples` points of its approach
  samples: 8
  capture_mm: 15.0             # an estimate beyond this is not trusted
  min_returns: 6
  edge_margin_mm: 2.0

# The PR2's kinematic model (rubikbot.kinematics; docs/kinematics.md). The URDF and meshes ship in
# rubikbot/robots/pr2/ (BSD, from example-robot-data; see its PROVENANCE.md). World frame = the URDF's
# base_footprint frame. Lengths in metres, angles in radians.
kinematics:
  urdf: "rubikbot:robots/pr2/urdf/pr2.urdf"
  srdf: "rubikbot:robots/pr2/srdf/pr2.srdf"   # its disable_collisions pairs are never checked
  base: {position: [0.0, 0.0, 0.0], quaternion: [0.0, 0.0, 0.0, 1.0]}
  fixed_joints:
    torso_lift_joint: 0.20     # torso height (0 .. 0.31): shoulders at z = 0.99
  cube:
    position: [0.42, 0.0, 0.75]   # in front of the chest, 0.24 m below the shoulders (docs/kinematics.md)
    edge_m: 0.057
  speed_scale: 0.35            # fraction of the URDF's velocity limits (set once; docs/kinematics.md)
  acceleration_rad_s2: 2.0     # trapezoidal profile acceleration per joint
  pregrasp_m: 0.05             # pre-grasp pose: this far back from contact (the pre-touch scan starts at 48 mm)
  clearance_m: 0.004           # a gap smaller than this already counts as a collision
  camera:                      # the head camera that inspects the cube (pybullet backend)
    link: high_def_optical_frame
    pan_joint: head_pan_joint
    tilt_joint: head_tilt_joint
  arms:
    left:
      joints: [l_shoulder_pan_joint, l_shoulder_lift_joint, l_upper_arm_roll_joint, l_elbow_flex_joint,
               l_forearm_roll_joint, l_wrist_flex_joint, l_wrist_roll_joint]
      tool_link: l_gripper_tool_frame
      tool_axes: {approach: "+x", pinch: "+y"}
      tool_offset_m: [0.003, 0.0, 0.0]   # pads end 9.5 mm beyond (docs/kinematics.md)
      home: [1.2, 0.0, 0.0, -1.6, 0.0, -0.5, 0.0]
      gripper:
        joints: [l_gripper_l_finger_joint, l_gripper_r_finger_joint, l_gripper_l_finger_tip_joint,
                 l_gripper_r_finger_tip_joint]
        open: 0.548
        closed: 0.33
      contact_links: [l_gripper_l_finger_tip_link, l_gripper_r_finger_tip_link, l_gripper_l_finger_link,
                      l_gripper_r_finger_link]
    right:
      joints: [r_shoulder_pan_joint, r_shoulder_lift_joint, r_upper_arm_roll_joint, r_elbow_flex_joint,
               r_forearm_roll_joint, r_wrist_flex_joint, r_wrist_roll_joint]
      tool_link: r_gripper_tool_frame
      tool_axes: {approach: "+x", pinch: "+y"}
      tool_offset_m: [0.003, 0.0, 0.0]   # pads end 9.5 mm beyond (docs/kinematics.md)
      home: [-1.2, 0.0, 0.0, -1.6, 0.0, -0.5, 0.0]
      gripper:
        joints: [r_gripper_l_finger_joint, r_gripper_r_finger_joint, r_gripper_l_finger_tip_joint,
                 r_gripper_r_finger_tip_joint]
        open: 0.548
        closed: 0.33
      contact_links: [r_gripper_l_finger_tip_link, r_gripper_r_finger_tip_link, r_gripper_l_finger_link,
                      r_gripper_r_finger_link]
