"""A scene built as a Python dictionary instead of a TOML file: the
sloshing tank with a deeper left side, varied over three depths.

    python examples/scene_in_python.py [END_TIME] [OUT_DIR]
"""

import sys

from smoothflow import scene

end_time = float(sys.argv[1]) if len(sys.argv) > 1 else 2.0
out = sys.argv[2] if len(sys.argv) > 2 else "runs/scene_in_python"

for left in (0.5, 0.7, 0.9):
    description = {
        "name": f"sloshing, left depth {left} m",
        "dim": 2,
        "dx": 0.025,
        "domain": {"lo": [-0.1, -0.1], "hi": [2.1, 1.6]},
        "numerics": {"end_time": end_time, "output_interval": 0.1},
        "fluid": [{"polygon": [[0, 0], [2, 0], [2, 0.3], [0, left]]}],
        "wall": [{"polyline": {"points": [[0, 1.5], [0, 0], [2, 0], [2, 1.5]]}}],
        "gauge": [{"name": "left", "start": [0.1, 0], "end": [0.1, 1.5]}],
    }
    sim = scene.build(scene.load(description), out=f"{out}/left_{left}")
    sim.run()
    level = sim.measures["gauges"].array()[:, 1]
    print(
        f"left depth {left} m: water level at the left wall between {level.min():.3f} and {level.max():.3f} m"
    )
