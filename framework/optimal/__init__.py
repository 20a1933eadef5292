"""Optimal-control machinery shared by the DDP/ECMS family of strategies.

* :mod:`.split` -- the ECMS power split: candidate tables per (interval, mode)
  and their Hamiltonian at a costate (thesis 5.5);
* :mod:`.ddp` -- the backward recursion over operating modes with transition
  costs (5.3-5.4);
* :mod:`.bisection` -- the costate search that hits a SoC target (5.6);
* :mod:`.solution_split` -- keeping SoC inside its window (5.7).
"""
