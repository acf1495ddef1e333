"""The motion layer: robot profiles, grasps, rules, the compiled transition table, plans, planners.

Modules (import what you need; nothing here builds a table on import):
- `profile`      load_profile(path) -> Profile (frozen dataclasses)
- `orientation`  world directions and the 24 cube orientations
- `grasps`       the 120 single-hand grasps (Grasp, GRASPS)
- `rules`        the predicates of DESIGN §4 and the grasp arithmetic of `rubikbot grasps`
- `compiler`     compile_table(profile) -> TransitionTable (cached on disk)
- `model`        RobotModel = profile + its table; load_model(path)
- `plan`         Action, Plan, Summary (JSON/YAML documents)
- `validate`     validate(plan, model, cube)
- `planners`     registry: planners.get("fsm")
"""
