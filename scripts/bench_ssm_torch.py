#!/usr/bin/env python3
"""Training throughput of the deep state-space model (paper 003, eq. 13) in PyTorch (CPU),
the same networks as actinf's `DeepSsm` for a given configuration: conv encoder (3x3,
padding 1, strides 2/1 alternating, LeakyReLU 0.01) -> concat(prev state, action) ->
Linear(hidden) -> LeakyReLU -> Linear(2d) Gaussian head (log-variance b*tanh(v/b));
LSTMCell(d+2, lstm) -> Linear(2d) prior head; decoder Linear(d -> C*h*w) -> LeakyReLU ->
[nearest upsample x stride, conv 3x3 + LeakyReLU] mirrored -> conv to 3 channels -> sigmoid.
Loss: sum_t KL[q||p] - ln N(o; dec(s), sigma^2 I) per frame, reparameterised samples,
Adam. (PyTorch's LSTMCell carries two bias vectors where ours has one: 4*lstm more
parameters, negligible work.) Prints JSON {"torch", "threads", "frames_per_s", "step_ms"}.

Used by `actinf bench ssm`; run alone:
  python3 scripts/bench_ssm_torch.py --config models/warehouse_ssm.config.json --steps 10
"""
import argparse, json, math, sys, time

def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", required=True, help="SsmConfig JSON")
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--seq-len", type=int, default=8)
    ap.add_argument("--threads", type=int, default=2)
    a = ap.parse_args()
    try:
        import torch
        import torch.nn as nn
        import torch.nn.functional as F
    except ImportError as e:
        print(json.dumps({"torch": None, "skipped": f"PyTorch not importable: {e}"}))
        return
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    c = json.load(open(a.config))
    H, W, C, d, A = c["height"], c["width"], c["channels"], c["state_dim"], c["action_dim"]
    fs, ss = c["filters"], c["strides"]
    bound, sigma = c["log_var_bound"], c["obs_sigma"]
    down = math.prod(ss)
    h0, w0 = H // down, W // down
    lrelu = lambda x: F.leaky_relu(x, 0.01)

    class Ssm(nn.Module):
        def __init__(self):
            super().__init__()
            chans = [C] + fs
            self.enc = nn.ModuleList(nn.Conv2d(chans[i], chans[i + 1], 3, ss[i], 1) for i in range(len(fs)))
            feat = fs[-1] * h0 * w0
            self.q_fc = nn.Linear(feat + d + A, c["hidden"])
            self.q_head = nn.Linear(c["hidden"], 2 * d)
            self.lstm = nn.LSTMCell(d + A, c["lstm"])
            self.p_head = nn.Linear(c["lstm"], 2 * d)
            self.dec_fc = nn.Linear(d, fs[-1] * h0 * w0)
            stages, cin = [], fs[-1]
            for i in reversed(range(len(fs))):
                if ss[i] > 1:
                    stages.append(("up", ss[i]))
                stages.append(("conv", nn.Conv2d(cin, fs[i], 3, 1, 1)))
                cin = fs[i]
            self.stages = stages
            self.dec_convs = nn.ModuleList(m for k, m in stages if k == "conv")
            self.out = nn.Conv2d(cin, C, 3, 1, 1)

        def gauss(self, y):
            m, lv = y[:, :d], y[:, d:]
            return m, bound * torch.tanh(lv / bound)

        def encode(self, x):
            for conv in self.enc:
                x = lrelu(conv(x))
            return x.flatten(1)

        def decode(self, s):
            x = lrelu(self.dec_fc(s)).reshape(s.shape[0], fs[-1], h0, w0)
            for k, m in self.stages:
                x = F.interpolate(x, scale_factor=m, mode="nearest") if k == "up" else lrelu(m(x))
            return torch.sigmoid(self.out(x))

        def loss(self, obs, act):
            B, T = obs.shape[:2]
            feats = self.encode(obs.reshape(B * T, C, H, W)).reshape(B, T, -1)
            prev = torch.zeros(B, d)
            hc = (torch.zeros(B, c["lstm"]), torch.zeros(B, c["lstm"]))
            kl, states = 0.0, []
            for t in range(T):
                at = act[:, t]
                x = torch.cat([prev, at], 1)
                hc = self.lstm(x, hc)
                pm, plv = self.gauss(self.p_head(hc[0]))
                qm, qlv = self.gauss(self.q_head(lrelu(self.q_fc(torch.cat([feats[:, t], prev, at], 1)))))
                kl = kl + 0.5 * (plv - qlv + (qlv.exp() + (qm - pm) ** 2) / plv.exp() - 1).sum()
                s = qm + (0.5 * qlv).exp() * torch.randn_like(qm)
                states.append(s)
                prev = s
            rec = self.decode(torch.stack(states, 1).reshape(B * T, d))
            m = C * H * W
            nll = ((obs.reshape(B * T, C, H, W) - rec) ** 2).sum() * (0.5 / sigma**2) \
                + B * T * m * (math.log(sigma) + 0.5 * math.log(2 * math.pi))
            return (kl + nll) / (B * T)

    model = Ssm()
    opt = torch.optim.Adam(model.parameters(), lr=1e-4)
    B, T = a.batch, a.seq_len
    obs = torch.rand(B, T, C, H, W)
    act = torch.randn(B, T, A) * 0.3

    def step():
        opt.zero_grad()
        l = model.loss(obs, act)
        l.backward()
        opt.step()
        return float(l.detach())

    for _ in range(2):
        step()
    t0 = time.perf_counter()
    for _ in range(a.steps):
        step()
    dt = time.perf_counter() - t0
    print(json.dumps({
        "torch": torch.__version__,
        "threads": a.threads,
        "params": sum(p.numel() for p in model.parameters()),
        "step_ms": 1e3 * dt / a.steps,
        "frames_per_s": a.steps * B * T / dt,
    }))

if __name__ == "__main__":
    main()
