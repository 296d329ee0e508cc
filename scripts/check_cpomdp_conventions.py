#!/usr/bin/env python3
"""Independent numpy re-implementation of tests/fixtures/cpomdp/CONVENTIONS.md.

Replays every cpomdp fixture with plain numpy (no cpomdp, no jax) following the written
conventions only, and compares with what cpomdp recorded (tolerance 1e-9, the one
actinf's issue asks for). Exit status 1 on any mismatch.

Usage: python3 scripts/check_cpomdp_conventions.py [FIXTURE_DIR]
"""
import glob
import json
import math
import os
import sys

import numpy as np

TOL = 1e-9


def R_of(md, x):
    nm = md.get("observation_noise_model")
    if nm is None:
        return np.array(md["observation_noise"])
    assert nm["kind"] == "beacon_quadratic_diag"
    return np.diag(np.array(nm["base"]) + np.array(nm["scale"]) * np.sum((x - np.array(nm["beacon"])) ** 2))


def logdet(M):
    Lc = np.linalg.cholesky(M)
    return 2.0 * np.sum(np.log(np.diag(Lc)))


def check(path):
    fx = json.load(open(path))
    md, pref, ex = fx["model"], fx["preference"], fx["expected"]
    A, B, C, Q = (np.array(md[k]) for k in ("dynamics_matrix", "control_matrix", "observation_matrix", "dynamics_noise"))
    tgt, Lam = np.array(pref["target"]), np.array(pref["precision"])
    mu, Sig = np.array(md["prior"]["mean"]), np.array(md["prior"]["cov"])
    n, m = A.shape[0], C.shape[0]
    worst = 0.0

    def cmp(what, a, b):
        nonlocal worst
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        d = float(np.max(np.abs(a - b) / np.maximum(1.0, np.abs(b))))
        worst = max(worst, d)
        if not d <= TOL:
            raise AssertionError(f"{os.path.basename(path)}: {what} differs by {d}")

    for t, (o, u, st) in enumerate(zip(fx["observations"], fx["actions"], ex["steps"])):
        o, u = np.array(o), np.array(u)
        mp = A @ mu + B @ u
        Sp = A @ Sig @ A.T + Q
        R = R_of(md, mp)
        S = C @ Sp @ C.T + R
        K = np.linalg.solve(S, C @ Sp).T
        mq = mp + K @ (o - C @ mp)
        Sq = (np.eye(n) - K @ C) @ Sp
        cmp(f"t{t} predicted_mean", mp, st["predicted_mean"])
        cmp(f"t{t} predicted_cov", Sp, st["predicted_cov"])
        cmp(f"t{t} gain", K, st["gain"])
        cmp(f"t{t} mean", mq, st["mean"])
        cmp(f"t{t} cov", Sq, st["cov"])
        # free energy with constants, prior = predicted belief
        Spi, Ri = np.linalg.inv(Sp), np.linalg.inv(R)
        negH = -0.5 * (n * math.log(2 * math.pi * math.e) + np.linalg.slogdet(Sq)[1])
        d = mq - mp
        pri = 0.5 * (n * math.log(2 * math.pi) + np.linalg.slogdet(Sp)[1] + np.trace(Spi @ Sq) + d @ Spi @ d)
        e = o - C @ mq
        lik = 0.5 * (m * math.log(2 * math.pi) + np.linalg.slogdet(R)[1] + np.trace(Ri @ C @ Sq @ C.T) + e @ Ri @ e)
        cmp(f"t{t} free_energy", negH + pri + lik, st["free_energy"])
        cmp(f"t{t} complexity", negH + pri, st["complexity"])
        cmp(f"t{t} accuracy", -lik, st["accuracy"])
        # EFE per policy
        for pi, (pol, rec) in enumerate(zip(fx["policies"], st["efe"])):
            mu_c, S_c = mq, Sq
            tot = np.zeros(3)
            for k, a in enumerate(pol):
                mpk = A @ mu_c + B @ np.array(a)
                Spk = A @ S_c @ A.T + Q
                Rk = R_of(md, mpk)
                Sk = C @ Spk @ C.T + Rk
                r = C @ mpk - tgt
                prag = 0.5 * r @ Lam @ r + 0.5 * np.trace(Lam @ Sk)
                epi = 0.5 * (logdet(Sk) - logdet(Rk))
                tr = rec["trace"][k]
                cmp(f"t{t} pol{pi} k{k} pragmatic", prag, tr["pragmatic"])
                cmp(f"t{t} pol{pi} k{k} epistemic", epi, tr["epistemic"])
                cmp(f"t{t} pol{pi} k{k} g", prag - epi, tr["g"])
                const = 0.5 * (m * math.log(2 * math.pi) - logdet(Lam))
                cmp(f"t{t} pol{pi} k{k} risk+ambiguity", tr["risk"] + tr["ambiguity"], prag - epi + const)
                tot += [prag - epi, prag, epi]
                Pxo = Spk @ C.T
                Sn = Spk - Pxo @ np.linalg.solve(Sk, Pxo.T)
                mu_c, S_c = mpk, 0.5 * (Sn + Sn.T)
                if "posterior_cov" in tr:
                    cmp(f"t{t} pol{pi} k{k} posterior_cov", S_c, tr["posterior_cov"])
            cmp(f"t{t} pol{pi} sums", tot, [rec["g"], rec["pragmatic"], rec["epistemic"]])
        mu, Sig = mq, Sq
    if "rts_smoother" in ex:
        # brute force: the joint Gaussian over x_0..x_{T-1} conditioned on all observations
        T = len(fx["observations"])
        m0, P0 = np.array(md["prior"]["mean"]), np.array(md["prior"]["cov"])
        cov = np.zeros((T * n, T * n))
        mean = np.zeros(T * n)
        for t in range(T):
            u = np.array(fx["actions"][t])
            mean[t * n:(t + 1) * n] = A @ (mean[(t - 1) * n:t * n] if t else m0) + B @ u
        # Cov(x_t, x_s) for s <= t: A^{t-s} Cov(x_s, x_s); Cov(x_t,x_t) = A Cov(x_{t-1}) A^T + Q
        diag = []
        for t in range(T):
            diag.append(A @ (diag[-1] if t else P0) @ A.T + Q)
        for t in range(T):
            for s_ in range(t + 1):
                blk = np.linalg.matrix_power(A, t - s_) @ diag[s_]
                cov[t * n:(t + 1) * n, s_ * n:(s_ + 1) * n] = blk
                cov[s_ * n:(s_ + 1) * n, t * n:(t + 1) * n] = blk.T
        H = np.kron(np.eye(T), C)
        Rb = np.kron(np.eye(T), np.array(md["observation_noise"]))
        y = np.concatenate([np.array(o) for o in fx["observations"]])
        Sy = H @ cov @ H.T + Rb
        G = cov @ H.T @ np.linalg.inv(Sy)
        pm = mean + G @ (y - H @ mean)
        pc = cov - G @ H @ cov
        for t in range(T):
            cmp(f"rts mean {t}", pm[t * n:(t + 1) * n], ex["rts_smoother"]["means"][t])
            cmp(f"rts cov {t}", pc[t * n:(t + 1) * n, t * n:(t + 1) * n], ex["rts_smoother"]["covs"][t])
    return worst


def main():
    d = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "tests", "fixtures", "cpomdp")
    bad = 0
    for p in sorted(glob.glob(os.path.join(d, "*.json"))):
        try:
            print(f"ok   {os.path.basename(p)} (max rel diff {check(p):.2e})")
        except AssertionError as e:
            bad += 1
            print(f"FAIL {e}")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
