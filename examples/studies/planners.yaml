# The three motion planners over 1,000 uniformly random states (one trial each, pre-touch on, the
# PR2's own error model): success, execution time, and planning time per cube.
#   rubikbot study examples/studies/planners.yaml -o planners.parquet --cluster local
#   rubikbot study --summary planners.parquet --plot planners.png
# The joint planner searches within a time budget (here 0.5 s per cube), so its rows depend on the
# machine's speed; fsm and sequential-optimal rows are reproducible.
name: planners
seed: 1000
planners: [fsm, sequential-optimal, joint]
pretouch: true
cubes:
  - {random: 1000}
trials: 1
planner_options:
  joint: {time_budget: 0.5}
