#!/usr/bin/env python3
"""Independent numpy re-implementation of tests/fixtures/pymdp/CONVENTIONS.md.

Reads every fixture in tests/fixtures/pymdp/, replays it with plain numpy following the
written conventions only (no pymdp import), and compares with what pymdp recorded.
It exists to prove that CONVENTIONS.md is a complete and correct description of
pymdp 1.0.4's numbers (the Rust implementation codes against that document).

Usage: python3 scripts/check_pymdp_conventions.py [FIXTURE_DIR]   (exit 1 on mismatch)
"""
import glob
import json
import os
import sys

import numpy as np
from scipy.special import digamma

EPS = np.finfo(np.float64).eps
TOL = 1e-10


def ln(x):
    return np.log(np.maximum(x, EPS))


def xlogy(x, y):
    return np.where(x == 0, 0.0, x * np.log(np.where(x == 0, 1.0, y)))


def softmax(x):
    e = np.exp(x - x.max())
    return e / e.sum()


def entropy(p):
    return -xlogy(p, np.maximum(p, EPS)).sum()


def contract(M, vecs, axes_keep):
    """Contract tensor M with vecs on all axes not in axes_keep (vecs in order of remaining axes)."""
    out = M
    # contract from the last axis backwards so indices stay valid
    axes = [i for i in range(M.ndim) if i not in axes_keep]
    for ax, v in sorted(zip(axes, vecs), key=lambda t: -t[0]):
        out = np.tensordot(out, v, axes=([ax], [0]))
    return out


def loglik(A, o):
    if isinstance(o, list):  # soft observation: sum_o o[o] ln A[o]
        o = np.array(o)
        return np.tensordot(o, np.where(o.reshape((-1,) + (1,) * (A.ndim - 1)) == 0, 0.0, ln(A)), axes=([0], [0]))
    return ln(A[o])  # one-hot observation


def marginal_ll(ll, qs, deps, f):
    """E over the other deps of ll (axes = deps), keeping factor f."""
    i = deps.index(f)
    others = [qs[d] for j, d in enumerate(deps) if j != i]
    return contract(ll, others, (i,))


def all_marginal_ll(lls, qs, Ad, nf):
    out = [np.zeros(1) for _ in range(nf)]
    for m, deps in enumerate(Ad):
        for f in deps:
            out[f] = out[f] + marginal_ll(lls[m], qs, deps, f)
    return out


def fpi(A, Ad, o, prior, num_iter):
    nf = len(prior)
    lls = [loglik(A[m], o[m]) for m in range(len(A))]
    if nf == 1:
        return [softmax(sum(lls) + ln(prior[0]))]
    lq = [np.zeros_like(p) for p in prior]
    for _ in range(num_iter):
        q = [softmax(x) for x in lq]
        mll = all_marginal_ll(lls, q, Ad, nf)
        lq = [mll[f] + ln(prior[f]) for f in range(nf)]
    return [softmax(x) for x in lq]


def expected_state(B, Bd, qs, u):
    return [contract(B[f][..., u[f]], [qs[d] for d in Bd[f]], (0,)) for f in range(len(B))]


def mmp(A, Ad, B, Bd, obs, acts, D, num_iter):
    T, nf = len(obs), len(D)
    lls = [[loglik(A[m], obs[t][m]) for m in range(len(A))] for t in range(T)]
    Bt = [[B[f][..., acts[t][f]] for f in range(nf)] for t in range(T - 1)]
    q = [[np.full(len(D[f]), 1.0 / len(D[f])) for f in range(nf)] for _ in range(T)]
    for _ in range(num_iter):
        new = []
        for tau in range(T):
            la = all_marginal_ll(lls[tau], q[tau], Ad, nf)
            row = []
            for f in range(nf):
                if tau == 0:
                    fwd = ln(D[f])
                else:
                    fwd = ln(contract(Bt[tau - 1][f], [q[tau - 1][d] for d in Bd[f]], (0,)))
                if tau < T - 1:
                    fwd = 0.5 * fwd
                bwd = np.zeros(len(D[f]))
                if tau < T - 1:
                    for g in range(nf):
                        if f not in Bd[g]:
                            continue
                        b = Bt[tau][g]  # axes: next, deps...
                        k = Bd[g].index(f)
                        others = [q[tau][d] for j, d in enumerate(Bd[g]) if j != k]
                        bm = contract(b, others, (0, 1 + k))  # (s_next_g, s_f)
                        bm = bm / np.maximum(bm.sum(-1, keepdims=True), EPS)
                        bwd = bwd + 0.5 * ln(q[tau + 1][g] @ bm)
                row.append(softmax(la[f] + fwd + bwd))
            new.append(row)
        q = new
    return q


def vfe_step(qs, prior, A, Ad, o):
    negH = sum(xlogy(q, np.maximum(q, EPS)).sum() for q in qs)
    ce = sum(-xlogy(q, np.maximum(p, EPS)).sum() for q, p in zip(qs, prior))
    acc = sum(contract(loglik(A[m], o[m]), [qs[d] for d in Ad[m]], ()) for m in range(len(A)))
    return negH + ce - acc


def vfe_seq(q, D, A, Ad, B, Bd, obs, acts):
    tot = 0.0
    for tau in range(len(q)):
        negH = sum(xlogy(x, np.maximum(x, EPS)).sum() for x in q[tau])
        acc = sum(contract(loglik(A[m], obs[tau][m]), [q[tau][d] for d in Ad[m]], ()) for m in range(len(A)))
        if tau == 0:
            dyn = sum(-xlogy(x, np.maximum(p, EPS)).sum() for x, p in zip(q[0], D))
        else:
            dyn = 0.0
            for f in range(len(B)):
                lb = ln(B[f][..., acts[tau - 1][f]])
                dyn -= contract(lb, [q[tau][f]] + [q[tau - 1][d] for d in Bd[f]], ())
        tot += negH + dyn - acc
    return tot


def wnorm(a):
    sa = np.maximum(a, EPS)
    ss = np.maximum(sa.sum(0), EPS)
    return (np.log(ss) - np.log(sa) + digamma(sa + 1) - digamma(ss + 1)) * (a > 0)


def efe(qs, pol, A, Ad, B, Bd, C, pA, pB):
    U = IG = PG = 0.0
    q = qs
    for t, u in enumerate(pol):
        qn = expected_state(B, Bd, q, u)
        for m in range(len(A)):
            qo = contract(A[m], [qn[d] for d in Ad[m]], (0,))
            Cm = C[m][t] if C[m].ndim > 1 else C[m]
            U += qo @ Cm
            HA = -xlogy(A[m], np.maximum(A[m], EPS)).sum(0)
            IG += entropy(qo) - contract(HA, [qn[d] for d in Ad[m]], ())
            if pA is not None:
                PG += qo @ contract(wnorm(pA[m]), [qn[d] for d in Ad[m]], (0,))
        if pB is not None:
            for f in range(len(B)):
                PG += qn[f] @ contract(wnorm(pB[f][..., u[f]]), [q[d] for d in Bd[f]], (0,))
        q = qn
    return U, IG, PG


def check(path):
    fx = json.load(open(path))
    md, pr, ex = fx["model"], fx["params"], fx["expected"]
    A = [np.array(a) for a in md["A"]]
    B = [np.array(b) for b in md["B"]]
    C = [np.array(c) for c in md["C"]]
    if pr["utility"] == "log_softmax":
        C = [c - c.max() - np.log(np.exp(c - c.max()).sum()) for c in C]
    D = [np.array(d) for d in md["D"]]
    nf = len(B)
    Ad = md.get("A_dependencies", [list(range(nf))] * len(A))
    Bd = md.get("B_dependencies", [[f] for f in range(nf)])
    pA = [np.array(a) for a in md["pA"]] if "pA" in md else None
    pB = [np.array(b) for b in md["pB"]] if "pB" in md else None
    pols = np.array(ex["policies"])
    E = np.array(md["E"]) if "E" in md else np.full(len(pols), 1.0 / len(pols))
    inf = pr["inference"]
    worst = 0.0

    def cmp(what, a, b):
        nonlocal worst
        d = float(np.max(np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))))
        worst = max(worst, d)
        if not d <= TOL:
            raise AssertionError(f"{os.path.basename(path)}: {what} differs by {d}")

    prior = D
    obs, acts = fx["observations"], fx["actions"]
    for t, step in enumerate(ex["steps"]):
        if inf["algo"] == "mmp":
            H = inf.get("inference_horizon") or (t + 1)
            t0 = max(0, t + 1 - H)
            win = mmp(A, Ad, B, Bd, obs[t0:t + 1], acts[t0:t], D, inf["num_iter"])
            qs = win[-1]
            cmp(f"step {t} qs_window", [np.concatenate(r) for r in win],
                [np.concatenate(r) for r in step["qs_window"]])
            F = vfe_seq(win, D, A, Ad, B, Bd, obs[t0:t + 1], acts[t0:t])
        else:
            qs = fpi(A, Ad, obs[t], prior, inf["num_iter"])
            F = vfe_step(qs, prior, A, Ad, obs[t])
        cmp(f"step {t} qs", np.concatenate(qs), np.concatenate([np.array(x) for x in step["qs"]]))
        if "free_energy" in step:
            cmp(f"step {t} F", F, step["free_energy"])
        comps = np.array([efe(qs, p, A, Ad, B, Bd, C, pA, pB) for p in pols])
        if "efe" in step:
            cmp(f"step {t} efe", comps,
                [[c["utility"], c["state_info_gain"], c["param_info_gain"]] for c in step["efe"]])
        w = np.array([pr["use_utility"], pr["use_states_info_gain"], pr["use_param_info_gain"]], dtype=float)
        G = comps @ w
        cmp(f"step {t} neg_efe", G, step["neg_efe"])
        cmp(f"step {t} q_pi", softmax(pr["gamma"] * G + ln(E)), step["q_pi"])
        if t < len(acts):
            prior = expected_state(B, Bd, qs, acts[t])
    if "smoothing" in ex:
        f = [np.array(st["qs"][0]) for st in ex["steps"]]
        Tn = len(f)
        sm = [None] * Tn
        sm[-1] = f[-1]
        joints = [None] * (Tn - 1)
        conds = []
        for t in range(Tn - 1):
            Bt = B[0][..., acts[t][0]]
            pred = Bt @ f[t]
            conds.append(Bt * f[t][None, :] / np.maximum(pred, EPS)[:, None])
        for t in range(Tn - 2, -1, -1):
            s_ = conds[t].T @ sm[t + 1]
            sm[t] = s_ / max(s_.sum(), EPS)
        for t in range(Tn - 1):
            joints[t] = conds[t] * sm[t + 1][:, None]
        cmp("smoothing marginals", np.array(sm), ex["smoothing"]["marginals"])
        cmp("smoothing joints", np.array(joints), ex["smoothing"]["joints"])
    for rec in ex.get("learning", []):
        t0, t1 = rec["window"]
        qs_h = [[np.array(x) for x in ex["steps"][t]["qs"]] for t in range(t0, t1 + 1)]
        if "pA" in rec:
            for m in range(len(A)):
                upd = np.array(pA[m], dtype=float)
                for k, t in enumerate(range(t0, t1 + 1)):
                    o = np.zeros(A[m].shape[0])
                    o[obs[t][m]] = 1.0
                    x = o
                    for d in Ad[m]:
                        x = np.multiply.outer(x, qs_h[k][d])
                    upd = upd + rec["lr_pA"] * x
                cmp(f"learning pA[{m}] {rec['window']}", upd, rec["pA"][m])
                cmp(f"learning A[{m}]", np.maximum(upd, EPS) / np.maximum(upd, EPS).sum(0), rec["A"][m])
        if "pB" in rec:
            for f in range(nf):
                upd = np.array(pB[f], dtype=float)
                for k, t in enumerate(range(t0 + 1, t1 + 1)):
                    x = qs_h[k + 1][f]
                    for d in Bd[f]:
                        x = np.multiply.outer(x, qs_h[k][d])
                    a = np.zeros(B[f].shape[-1])
                    a[acts[t - 1][f]] = 1.0
                    upd = upd + rec["lr_pB"] * np.multiply.outer(x, a)
                cmp(f"learning pB[{f}] {rec['window']}", upd, rec["pB"][f])
        if "pD" in rec:
            for f in range(nf):
                pD = np.array(md["pD"][f])
                cmp(f"learning pD[{f}]", pD + rec["lr_pD"] * np.array(ex["steps"][0]["qs"][f]) * (pD > 0), rec["pD"][f])
    return worst


def main():
    d = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "tests", "fixtures", "pymdp")
    bad = 0
    paths = sorted(glob.glob(os.path.join(d, "*.json")))
    if len(sys.argv) <= 1:  # default: the conformance fixtures and the bench models
        paths += sorted(glob.glob(os.path.join(d, "..", "bench", "*.json")))
    for p in paths:
        try:
            w = check(p)
            print(f"ok   {os.path.basename(p)} (max abs diff {w:.2e})")
        except AssertionError as e:
            bad += 1
            print(f"FAIL {e}")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
