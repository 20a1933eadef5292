"""The benchmarks (``emsbench bench``) and the real-car comparison: measurements of emsbench, not part of its model.

- :mod:`emsbench.bench.run`: the fixed benchmark problems, their timings, FASTSim as a peer and the grid convergence;
- :mod:`emsbench.bench.startup`: whole commands' start-up;
- :mod:`emsbench.bench.study`: a study's overhead per run;
- :mod:`emsbench.bench.growth`: the cost against the route's length;
- :mod:`emsbench.bench.real_car`: the model against published figures of the real car.
"""
