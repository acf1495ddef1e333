# A second robot: a pair of fast industrial arms with short-stroke grippers on a wide wrist, mounted
# above and beside the cube so that each arm reaches all six headings. Shows that the profile, not the code,
# carries the robot: `rubikbot plan SCRAMBLE --robot examples/fast_arms.yaml`.
name: fast-arms
description: >-
  Two fast 7-axis arms with parallel grippers; wide wrist range; both arms reach every heading.

arms:
  left:
    headings: ["+x", "-x", "+y", "-y", "+z", "-z"]
  right:
    headings: ["+x", "-x", "+y", "-y", "+z", "-z"]

rules:
  sole_hold_depths: [2]
  turner: {depth: 1, span: C}
  turn_angles: [90, -90, 180, -180]
  reorient_angles: [90, -90, 180, -180]
  reorient_spans: [C]

start:
  orientation: UF
  left: "-y/r0/d2/C"
  right: away

durations:
  transit_s: 0.6
  reposition_s: 0.45
  approach_s: 0.25
  retreat_s: 0.2
  close_s: 0.15
  open_s: 0.12
  roll_90_s: 0.3
  roll_180_s: 0.5
  pretouch_s: 0.2

fsm:
  left:
    faces: FBR
    grasps: ["-y/r0/d2/LC", "-y/r0/d2/C", "-y/r0/d2/CR"]
  right:
    faces: UDL
    grasps: ["+y/r1/d2/LC", "+y/r1/d2/C", "+y/r1/d2/CR"]

error_model: {}
pretouch: {}
