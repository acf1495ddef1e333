"""The motion layer: robot profiles, grasps, rules, the compiled transition table, plans, planners.

Modules (import what you need; nothing here builds a table on import; the model is in docs/motion.md,
the joint planner's parts in docs/joint.md):
- `profile`      load_profile(path) -> Profile (frozen dataclasses)
- `orientation`  world directions and the 24 cube orientations
- `grasps`       the 120 single-hand grasps (Grasp, GRASPS)
- `rules`        the rules as predicates on grasps, and the grasp arithmetic of `rubikbot grasps`
- `compiler`     compile_table(profile) -> TransitionTable (cached on disk)
- `model`        RobotModel = profile + its table; load_model(path)
- `plan`         Action, Plan, Summary (JSON/YAML documents)
- `validate`     validate(plan, model, cube)
- `schedule`     the compressed graph of schedules, their named steps, Schedule and its replay
- `macro`        planner(table): the exact programme over face-turn sequences; MacroPlanner on uniform
                 tables (cached class tables)
- `tablemacro`   TableMacroPlanner: the same on any table (per-edge durations, missing edges)
- `costsearch`   pricers of face-turn sequences (ExactPricer, QuickPricer) and the cost-guided search
- `bounds`       a lower bound on the execution time of any plan under the rules
- `planners`     registry: planners.get("fsm"), planners.options("joint")
"""
