import sys, time, torch, numpy as np
from rwam_drake.wam.presets import WAM_S
from rwam_drake.wam import MoTDenoiser, set_torch_threads
from rwam_drake.wam.sampler import WindowSampler
from rwam_drake.speed import observations
set_torch_threads(int(sys.argv[1]))
cfg = WAM_S(state_dim=72, action_dim=43, action_space="joint_targets")
torch.manual_seed(0); model = MoTDenoiser(cfg).eval()
with torch.no_grad():
    g = torch.Generator().manual_seed(0)
    for p in model.parameters(): p.add_(0.02 * torch.randn(p.shape, generator=g))
mode = sys.argv[2]
if mode == "compile":
    model.denoise = torch.compile(model.denoise, dynamic=False)
    model.encode_context = torch.compile(model.encode_context, dynamic=False)
s = WindowSampler(model, method="rolling", seed=0)
obs = observations(cfg, 60, 0)
t0 = time.perf_counter()
for i in range(3): s.next_chunk(obs[i])
print("warm-up", round(time.perf_counter() - t0, 1), "s", flush=True)
t = []
for i in range(3, 60):
    t0 = time.perf_counter(); s.next_chunk(obs[i]); t.append((time.perf_counter() - t0) * 1e3)
print(mode, "median ms", round(float(np.median(t)), 2), "chunk0", s.last_chunk[0, :3] if hasattr(s, "last_chunk") else "")
