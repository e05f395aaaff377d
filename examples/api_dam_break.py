"""A dam break written with the Python API: particles, scheme, run, probe.

python examples/api_dam_break.py [END_TIME] [OUT_DIR]
"""

import sys

import numpy as np

from smoothflow import Domain, Model, Particles, Scheme, Simulation
from smoothflow.geometry import lattice, tank_walls
from smoothflow.measure import Probes
from smoothflow.particles import FLUID, WALL
from smoothflow.timestep import TimeStepPolicy
from smoothflow.walls import Planes

end_time = float(sys.argv[1]) if len(sys.argv) > 1 else 1.0
out = sys.argv[2] if len(sys.argv) > 2 else "runs/api_dam_break"

dx, H = 0.02, 1.0  # spacing, column height [m]
water = lattice([0.0, 0.0], [0.5, H], dx)  # a 0.5 m x 1 m column
walls = tank_walls([2.0, 1.5], 1.5, dx, layers=3)  # open tank 2 m long
rho0, c0 = 1000.0, 10 * np.sqrt(2 * 9.81 * H)  # c0: ten times the fall speed
particles = Particles.concat(
    Particles(x=water, v=0.0, m=rho0 * dx**2, rho=rho0, kind=FLUID),
    Particles(x=walls, v=0.0, m=rho0 * dx**2, rho=rho0, kind=WALL),
)
scheme = Scheme(dim=2, h=dx, c0=c0, rho0=rho0, kernel="quintic", alpha=0.02, g=(0.0, -9.81), dx=dx)
model = Model(
    particles,
    Domain([-0.1, -0.1], [2.1, 4.0], [False, False]),
    scheme,
    walls=Planes.open_box([2.0, 1.5]),
    skin=0.05,
)
sim = Simulation(
    model, end_time, TimeStepPolicy(), out=out, output_interval=0.05, name="API dam break"
)
sim.record(Probes(sim, {"right_wall": [2.0, 0.05]}, interval=0.005))
stats = sim.run(progress=True)
print(f"{stats.steps} steps; probes.csv and probes.png in {out}")
