# Robot profile: two Franka Emika Panda arms facing each other across the cube (a second kinematic
# model: another robot is a new profile, not new code). The URDF and meshes come from the pybullet
# wheel's own data (pybullet_data/franka_panda, Apache-2.0 licence text next to it). World frame: +x
# forward, +y to the left, +z up; the left arm stands at +y facing -y, the right at -y facing +y.
name: panda-pair
description: >-
  Two Franka Emika Panda arms with their parallel grippers, on one table 1.0 m apart facing each
  other, the cube held between them 0.5 m above the table top (each base 0.5 m from the cube). The
  rules and constants are the PR2's; reach, collisions and arm-move durations come from the
  kinematic validation (docs/kinematics.md, "The Panda pair").

arms:
  left:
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

# The kinematic model (docs/kinematics.md). Each arm is its own URDF body at its own base pose.
kinematics:
  cube:
    position: [0.45, 0.0, 0.5]   # 0.5 m from each base: at 0.45 m the arm pointing straight at the cube
                                 # is so folded that its pre-grasp hits its own links (docs/kinematics.md)
    edge_m: 0.057
  speed_scale: 0.35
  acceleration_rad_s2: 2.0
  pregrasp_m: 0.08
  clearance_m: 0.004
  arms:
    left:
      urdf: "pybullet_data:franka_panda/panda.urdf"
      base: {position: [0.45, 0.5, 0.0], quaternion: [0.0, 0.0, -0.7071067811865476, 0.7071067811865476]}
      joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
      tool_link: panda_grasptarget
      tool_axes: {approach: "+z", pinch: "+y"}
      tool_offset_m: [0.0, 0.0, 0.0]
      home: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
      gripper:
        joints: [panda_finger_joint1, panda_finger_joint2]
        open: 0.04
        closed: 0.0285
      contact_links: [panda_leftfinger, panda_rightfinger]
    right:
      urdf: "pybullet_data:franka_panda/panda.urdf"
      base: {position: [0.45, -0.5, 0.0], quaternion: [0.0, 0.0, 0.7071067811865476, 0.7071067811865476]}
      joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
      tool_link: panda_grasptarget
      tool_axes: {approach: "+z", pinch: "+y"}
      tool_offset_m: [0.0, 0.0, 0.0]
      home: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]
      gripper:
        joints: [panda_finger_joint1, panda_finger_joint2]
        open: 0.04
        closed: 0.0285
      contact_links: [panda_leftfinger, panda_rightfinger]
