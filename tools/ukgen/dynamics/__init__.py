"""The sympy side of the dynamics: symbolic models and their derivation into plain numpy code."""
