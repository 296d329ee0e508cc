#!/usr/bin/env python3
"""Side-by-side reference for benches/world.rs: MiniWorld's simplest room at 80x60.

Usage (headless, software GL on one core):
    pip install miniworld
    LP_NUM_THREADS=1 python3 scripts/bench_miniworld.py
then compare with `cargo run --release --example render_timing` run right after on the
same machine. MiniWorld renders RGB only (no depth or semantics) and each step also
runs its (trivial) dynamics.
"""
import os, time
os.environ.setdefault("PYGLET_HEADLESS", "true")
import pyglet
pyglet.options["headless"] = True
import gymnasium as gym
import miniworld
env = gym.make("MiniWorld-OneRoom-v0", obs_width=80, obs_height=60)
obs, _ = env.reset(seed=0)
print("obs", obs.shape)
n = 1000
t0 = time.perf_counter(); c0 = time.process_time()
for i in range(n):
    obs, r, term, trunc, _ = env.step(env.action_space.sample())
    if term or trunc:
        env.reset()
dt = time.perf_counter() - t0; dc = time.process_time() - c0
print(f"MiniWorld OneRoom 80x60 RGB: {n/dt:.0f} steps/s wall, {n/dc:.0f} per CPU-second")
