#!/usr/bin/env python3
"""Time pymdp 1.0.4 (JAX, jitted, float64) infer_states / infer_policies on the bench models.

Usage:
  python3 scripts/bench_pymdp.py [--runs N] [--warmup N] [--dir DIR] [--models a,b] [--regenerate]

The models live in tests/fixtures/bench/<name>.json (same format as the pymdp conformance
fixtures: {"model": ..., "params": ..., "observations": [[o_m...]]}) so that the Rust bench
(`actinf bench pomdp`) times the identical models. They are generated deterministically
(seeded) by this script when missing or with --regenerate; otherwise they are loaded from
the JSON files, and pymdp is timed on exactly what the files hold.

Models:
  tmaze          4 locations x 2 contexts, 3 modalities, policy_len 2 (16 policies), gamma 16
  grid5x5        25 states, noisy location obs, 4 moves, policy_len 3 (64 policies)
  random_2x20    2 factors x 20 states, 3 modalities x 10 outcomes (each depends on both
                 factors), controls [3, 3], policy_len 3 (729 policies), seed 20240601

Each file also holds "expected": {"policies", "steps": [{"qs", "neg_efe", "q_pi"}]} for the
one observation, computed by pymdp (non-jitted) at generation, so the Rust bench can check
its numbers before timing.

Calls (each a jitted equinox.filter_jit closure, arguments already on device):
  infer_states    Agent.infer_states(obs, prior)  (fpi, num_iter from params, default 16)
  infer_policies  Agent.infer_policies(qs)        (utility + state info gain)
Each call is compiled and run `--warmup` times first, then timed `--runs` times with
block_until_ready; the median wall time is reported. One JSON line per model and call:
  {"model": "...", "call": "...", "seconds": median, "runs": N, "min_seconds": ..., ...}
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

import jax

jax.config.update("jax_enable_x64", True)
import equinox as eqx  # noqa: E402
import jax.numpy as jnp  # noqa: E402

from pymdp.agent import Agent  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import gen_pymdp_fixtures as gen  # noqa: E402  (T-maze and grid constructors)

DEFAULT_DIR = os.path.join(HERE, "..", "tests", "fixtures", "bench")


def params_for(policy_len, gamma=1.0, num_iter=16):
    return {
        "policy_len": policy_len,
        "gamma": gamma,
        "alpha": 1.0,
        "inference": {"algo": "fpi", "num_iter": num_iter},
        "use_utility": True,
        "use_states_info_gain": True,
        "use_param_info_gain": False,
        "utility": "raw",
    }


def make_models():
    out = {}
    A, B, C, D, Ad = gen.tmaze()
    m = gen.model_dict(A, B, C, D, A_dependencies=Ad)
    m.pop("C_for_pymdp")
    out["tmaze"] = {"model": m, "params": params_for(2, gamma=16.0), "observations": [[0, 0, 1]], "actions": []}

    A, B, C, D = gen.grid()
    m = gen.model_dict(A, B, C, D)
    m.pop("C_for_pymdp")
    out["grid5x5"] = {"model": m, "params": params_for(3, gamma=4.0), "observations": [[6]], "actions": []}

    rng = np.random.default_rng(20240601)
    ns, no, nc = [20, 20], [10, 10, 10], [3, 3]
    A = [gen.rand_cat(rng, (k, 20, 20), conc=0.5) for k in no]
    B = [gen.rand_cat(rng, (ns[f], ns[f], nc[f]), conc=0.3) for f in range(2)]
    C = [rng.normal(size=k) for k in no]
    D = [gen.normalize(rng.random(k) + 0.1) for k in ns]
    m = gen.model_dict(A, B, C, D)
    m.pop("C_for_pymdp")
    out["random_2x20"] = {"model": m, "params": params_for(3, gamma=1.0), "observations": [[3, 7, 1]], "actions": []}
    for name, obj in out.items():
        obj["name"] = name
        obj["generator"] = "scripts/bench_pymdp.py"
        # what pymdp computes for the bench call, so the Rust bench can check before timing
        agent = build(obj)
        qs = agent.infer_states([jnp.array([o]) for o in obj["observations"][0]], agent.D)
        q_pi, neg_efe = agent.infer_policies(qs)
        obj["expected"] = {
            "policies": np.asarray(agent.policies.policy_arr).tolist(),
            "steps": [{
                "qs": [np.asarray(q)[0, -1].tolist() for q in qs],
                "neg_efe": np.asarray(neg_efe)[0].tolist(),
                "q_pi": np.asarray(q_pi)[0].tolist(),
            }],
        }
    return out


def load_or_make(d, regenerate):
    names = ["tmaze", "grid5x5", "random_2x20"]
    paths = {n: os.path.join(d, n + ".json") for n in names}
    if regenerate or not all(os.path.exists(p) for p in paths.values()):
        os.makedirs(d, exist_ok=True)
        for n, obj in make_models().items():
            gen.write_json(paths[n], obj)
    return {n: json.load(open(p)) for n, p in paths.items()}


def build(obj):
    md, pr = obj["model"], obj["params"]
    kw = dict(
        A=[jnp.array(a) for a in md["A"]],
        B=[jnp.array(b) for b in md["B"]],
        C=[jnp.array(c) for c in md["C"]],
        D=[jnp.array(d) for d in md["D"]],
        gamma=pr["gamma"],
        alpha=pr["alpha"],
        policy_len=pr["policy_len"],
        num_iter=pr["inference"]["num_iter"],
        inference_algo=pr["inference"]["algo"],
        use_utility=pr["use_utility"],
        use_states_info_gain=pr["use_states_info_gain"],
        use_param_info_gain=pr["use_param_info_gain"],
    )
    if "A_dependencies" in md:
        kw["A_dependencies"] = md["A_dependencies"]
    if "B_dependencies" in md:
        kw["B_dependencies"] = md["B_dependencies"]
    return Agent(**kw)


@eqx.filter_jit
def _infer_states(agent, obs, prior):
    return agent.infer_states(obs, prior)


@eqx.filter_jit
def _infer_policies(agent, qs):
    return agent.infer_policies(qs)


def timeit(fn, warmup, runs):
    for _ in range(warmup):
        jax.block_until_ready(fn())
    ts = []
    for _ in range(runs):
        t0 = time.perf_counter()
        jax.block_until_ready(fn())
        ts.append(time.perf_counter() - t0)
    return ts


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--dir", default=DEFAULT_DIR)
    ap.add_argument("--models", default="tmaze,grid5x5,random_2x20")
    ap.add_argument("--regenerate", action="store_true")
    args = ap.parse_args()
    models = load_or_make(args.dir, args.regenerate)
    for name in args.models.split(","):
        obj = models[name]
        agent = build(obj)
        obs = [jnp.array([o]) for o in obj["observations"][0]]
        prior = agent.D
        qs = _infer_states(agent, obs, prior)
        n_pol = agent.policies.num_policies
        for call, fn in (
            ("infer_states", lambda: _infer_states(agent, obs, prior)),
            ("infer_policies", lambda: _infer_policies(agent, qs)),
        ):
            ts = timeit(fn, args.warmup, args.runs)
            print(json.dumps({
                "model": name,
                "call": call,
                "seconds": float(np.median(ts)),
                "min_seconds": float(np.min(ts)),
                "runs": args.runs,
                "num_policies": n_pol,
                "backend": jax.default_backend(),
                "pymdp_version": "1.0.4",
                "float64": True,
            }), flush=True)


if __name__ == "__main__":
    main()
