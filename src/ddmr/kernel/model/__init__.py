"""The robot model: parameters, kinematics and Lagrange dynamics (``derivation``: the sympy
derivation the tests check the compiled model against)."""
