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

# Read by rubikbot.sensing (validated there).
error_model: {}
pretouch: {}
