"""Reading the OBJ meshes rwam_drake.robots writes (test helper)."""
import numpy as np


def read_obj(path):
    """(vertices (V, 3), face lines) of an OBJ file."""
    lines = path.read_text().splitlines()
    v = np.array([[float(x) for x in ln.split()[1:4]] for ln in lines if ln.startswith("v ")])
    return v, [ln for ln in lines if ln.startswith("f ")]
