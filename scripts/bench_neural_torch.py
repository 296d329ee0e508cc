#!/usr/bin/env python3
"""PyTorch side of `actinf bench neural` (see src/generative/neural/bench.rs).

Times the same workloads as the Rust side and prints one JSON object:
{"torch": version, "threads": n, "times_ms": {name: {"wall_ms", "cpu_ms"}}} or {"skipped": reason}.
"""
import argparse
import json
import sys
import time


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=10)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    try:
        import torch
        import torch.nn as nn
    except ImportError as e:  # torch absent: the bench prints our side only
        print(json.dumps({"skipped": f"PyTorch not installed ({e})", "torch": None}))
        return
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    act = lambda: nn.LeakyReLU(0.01)

    def timeit(f):
        """Best wall time and CPU time per repetition (ms), as the Rust side."""
        for _ in range(2):
            f()
        reps = max(1, args.reps)
        best = float("inf")
        c0 = time.process_time()
        for _ in range(reps):
            t = time.perf_counter()
            f()
            best = min(best, (time.perf_counter() - t) * 1e3)
        cpu = (time.process_time() - c0) * 1e3 / reps
        return {"wall_ms": best, "cpu_ms": cpu}

    times = {}
    chans = [32, 32, 64, 64, 128, 128, 256, 256]
    strides = [2, 1, 2, 1, 2, 1, 2, 1]
    layers, cin = [], 3
    for c, s in zip(chans, strides):
        layers += [nn.Conv2d(cin, c, 3, s, 1), act()]
        cin = c
    enc = nn.Sequential(*layers)
    opt = torch.optim.AdamW(enc.parameters(), lr=1e-4)
    x8 = torch.rand(8, 3, 64, 80) * 2 - 1

    def enc_train():
        opt.zero_grad(set_to_none=True)
        loss = enc(x8).pow(2).mean()
        loss.backward()
        opt.step()

    times["encoder-train"] = timeit(enc_train)
    x30 = torch.rand(30, 3, 64, 80) * 2 - 1

    def enc_infer():
        with torch.no_grad():
            enc(x30)

    times["encoder-infer"] = timeit(enc_infer)

    class Dec(nn.Module):
        def __init__(self):
            super().__init__()
            self.fc = nn.Linear(32, 256 * 4 * 5)
            spec = ["c256", "up", "c256", "c128", "up", "c128", "c64", "up", "c64", "c32", "up", "c32"]
            mods, c = [], 256
            for s in spec:
                if s == "up":
                    mods.append(nn.Upsample(scale_factor=2, mode="nearest"))
                else:
                    o = int(s[1:])
                    mods += [nn.Conv2d(c, o, 3, 1, 1), act()]
                    c = o
            mods.append(nn.Conv2d(c, 3, 3, 1, 1))
            self.body = nn.Sequential(*mods)
            self.act = act()

        def forward(self, z):
            return self.body(self.act(self.fc(z)).view(-1, 256, 4, 5))

    dec = Dec()
    dopt = torch.optim.AdamW(dec.parameters(), lr=1e-4)
    z = torch.rand(8, 32) * 2 - 1
    target = torch.rand(8, 3, 64, 80) * 2 - 1

    def dec_train():
        dopt.zero_grad(set_to_none=True)
        loss = (dec(z) - target).pow(2).mean()
        loss.backward()
        dopt.step()

    times["decoder-train"] = timeit(dec_train)

    cell = nn.LSTMCell(512, 512)
    lopt = torch.optim.AdamW(cell.parameters(), lr=1e-4)
    xs = [torch.rand(30, 512) * 2 - 1 for _ in range(10)]

    def run():
        h = torch.zeros(30, 512)
        c = torch.zeros(30, 512)
        for x in xs:
            h, c = cell(x, (h, c))
        return h

    def lstm_fwd():
        with torch.no_grad():
            run()

    def lstm_train():
        lopt.zero_grad(set_to_none=True)
        loss = run().pow(2).mean()
        loss.backward()
        lopt.step()

    times["lstm-forward"] = timeit(lstm_fwd)
    times["lstm-train"] = timeit(lstm_train)

    # convT-train: ANS-style decoder, 4x4 kernels, stride 2, 64->32->16->2, 8x8 -> 64x64.
    up = nn.Sequential(
        nn.ConvTranspose2d(64, 32, 4, 2, 1), nn.ReLU(),
        nn.ConvTranspose2d(32, 16, 4, 2, 1), nn.ReLU(),
        nn.ConvTranspose2d(16, 2, 4, 2, 1),
    )
    uopt = torch.optim.AdamW(up.parameters(), lr=1e-4)
    zu = torch.rand(8, 64, 8, 8) * 2 - 1
    tu = torch.rand(8, 2, 64, 64) * 2 - 1

    def convt_train():
        uopt.zero_grad(set_to_none=True)
        loss = (up(zu) - tu).pow(2).mean()
        loss.backward()
        uopt.step()

    times["convT-train"] = timeit(convt_train)

    # gru-train: GRUCell(256, 256), 20 steps, batch 8.
    gru = nn.GRUCell(256, 256)
    gopt = torch.optim.AdamW(gru.parameters(), lr=1e-4)
    gxs = [torch.rand(8, 256) * 2 - 1 for _ in range(20)]

    def gru_train():
        gopt.zero_grad(set_to_none=True)
        h = torch.zeros(8, 256)
        for x in gxs:
            h = gru(x, h)
        loss = h.pow(2).mean()
        loss.backward()
        gopt.step()

    times["gru-train"] = timeit(gru_train)
    print(json.dumps({"torch": torch.__version__, "threads": torch.get_num_threads(), "times_ms": times}))


if __name__ == "__main__":
    sys.exit(main())
