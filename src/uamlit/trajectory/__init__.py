"""Chapters 4-5, the flight: the model of the paper (``dynamics``), the optimal control problem
(``ocp``), the bound-driven Algorithm 1 (``algorithm1``), the lower bound on the flight time
(``bounds``), verification as flown (``verify``) and the BL1 baseline (``baselines``). The public API is
these modules; names are imported from them."""

__all__ = ["dynamics", "ocp", "algorithm1", "bounds", "verify", "baselines"]
