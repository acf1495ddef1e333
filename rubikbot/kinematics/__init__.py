"""The robot's kinematics: the shipped robot model, 6-DoF grasp poses, IK, collision checks, arm
motion planning with time parameterisation, and the validation of the transition table
(docs/kinematics.md).

Needs the `robot` extra (`pip install 'rubikbot[robot]'`) for the motion planner (OMPL).
"""
