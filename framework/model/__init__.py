"""The model: the problem's parts (route kinematics, wheel demand, transitions), each with its fields declared.

:class:`emsbench.problem.Problem` is made of these parts; strategies and the judge read the problem, not the
parts.
"""
