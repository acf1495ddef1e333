# How the success rate falls as actuation noise grows, with and without pre-touch, for the FSM and
# the joint planner: every motion error sigma of the PR2 profile (initial pose, transit, approach,
# wrist roll, slip, drift) scaled from 0.5x to 3x. The task is one Rubiks-M-N sequence: M trials of
# the same N random face turns (so turns before failure can be measured well beyond a solve).
#   rubikbot study examples/studies/noise_sweep.yaml -o noise.csv --workers 2
#   rubikbot study --summary noise.csv --plot noise.png
name: noise-sweep
seed: 2020
planners: [fsm, joint]
robots: [pr2]
error_scales: [0.5, 1, 1.5, 2, 2.5, 3]
pretouch: [true, false]
cubes:
  - {protocol: 100-30}
backends: [dryrun]
