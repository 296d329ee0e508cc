#!/usr/bin/env python3
"""Generate Fast Marching fixtures with scikit-fmm for tests/world_fmm.rs.

Usage:  pip install scikit-fmm numpy && python3 scripts/gen_fmm_fixtures.py

Writes tests/fixtures/fmm/<case>_o<order>.json with the flat row-major inputs
(phi, mask, dx) and skfmm.distance's output (null where masked / unreached).
"""
import json
import os

import numpy as np
import skfmm

OUT = os.path.join(os.path.dirname(__file__), "..", "tests", "fixtures", "fmm")


def point_source(shape, src):
    phi = np.ones(shape)
    phi[src] = 0.0
    return phi


def cases():
    rng = np.random.RandomState(20240601)
    # 1. Open grid, point source (the geodesic use case), square 5 cm cells.
    yield "open_point", point_source((30, 40), (12, 17)), np.zeros((30, 40), bool), [0.05, 0.05]
    # 2. Open grid, signed circle level set off the grid nodes (interface initialisation).
    yy, xx = np.mgrid[0:41, 0:41]
    phi = np.sqrt((xx - 20.3) ** 2 + (yy - 19.7) ** 2) - 7.2
    yield "open_circle", phi, np.zeros(phi.shape, bool), [1.0, 1.0]
    # 3. Cluttered: random rectangles as masked obstacles, point source.
    mask = np.zeros((48, 48), bool)
    for _ in range(14):
        r, c = rng.randint(0, 44, size=2)
        h, w = rng.randint(1, 7, size=2)
        mask[r:r + h, c:c + w] = True
    mask[5, 5] = False
    yield "cluttered_rects", point_source(mask.shape, (5, 5)), mask, [0.05, 0.05]
    # 4. Cluttered: rooms with walls and door gaps plus an enclosed (unreachable) pocket.
    mask = np.zeros((40, 60), bool)
    mask[:, 20] = True
    mask[15:18, 20] = False
    mask[25, :] = True
    mask[25, 40:43] = False
    mask[25, 8:10] = False
    mask[30:36, 48:55] = True
    mask[32:34, 50:53] = False  # hole inside the block: never reached
    yield "cluttered_rooms", point_source(mask.shape, (3, 3)), mask, [0.1, 0.1]
    # 5. Anisotropic spacing with random clutter.
    mask = rng.rand(25, 35) < 0.18
    mask[12, 17] = False
    yield "aniso_random", point_source(mask.shape, (12, 17)), mask, [0.1, 0.05]


def main():
    os.makedirs(OUT, exist_ok=True)
    for name, phi, mask, dx in cases():
        for order in (1, 2):
            m = np.ma.MaskedArray(phi, mask)
            d = skfmm.distance(m, dx=dx, order=order)
            dm = np.ma.getmaskarray(d).ravel()
            dv = np.ma.getdata(d).ravel()
            dist = [None if dm[i] else float(dv[i]) for i in range(phi.size)]
            doc = {
                "name": name,
                "generator": "skfmm %s distance(order=%d)" % (skfmm.__version__, order),
                "rows": phi.shape[0],
                "cols": phi.shape[1],
                "dx": dx,
                "order": order,
                "phi": [float(v) for v in phi.flat],
                "mask": [bool(v) for v in mask.flat],
                "distance": dist,
            }
            with open(os.path.join(OUT, "%s_o%d.json" % (name, order)), "w") as f:
                json.dump(doc, f)


if __name__ == "__main__":
    main()
