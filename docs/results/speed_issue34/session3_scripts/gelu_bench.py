import time, torch, statistics as st
from rwam_drake.wam.presets import WAM_S
from rwam_drake.speed import _synthetic_batch
from rwam_drake.wam import MoTDenoiser, flow_matching_loss, set_torch_threads
set_torch_threads(1)
cfg = WAM_S(state_dim=72, action_dim=43, action_space="joint_targets")
B, W = 32, cfg.window
batch = _synthetic_batch(cfg, B, W, torch.Generator().manual_seed(0))  # the benchmark's own batch
def make(approx):
    torch.manual_seed(0); m = MoTDenoiser(cfg)
    for mod in m.modules():
        if isinstance(mod, torch.nn.GELU): mod.approximate = approx
    return m, torch.optim.AdamW(m.parameters(), lr=1e-3)
ms = {a: make(a) for a in ("tanh", "none")}
ts = {a: [] for a in ms}
for s in range(12):
    for a, (m, opt) in ms.items():
        t = time.perf_counter()
        loss, _ = flow_matching_loss(m, batch, torch.Generator().manual_seed(s), cfg)
        opt.zero_grad(set_to_none=True); loss.backward(); opt.step()
        if s >= 2: ts[a].append(time.perf_counter() - t)
print({a: round(st.median(v), 3) for a, v in ts.items()})
