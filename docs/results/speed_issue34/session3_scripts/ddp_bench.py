"""torchrun --nproc_per_node 2 ddp_bench.py B STEPS  (or plain python: one process, threads from argv[3])"""
import os, sys, time, torch, statistics as st
from rwam_drake.wam.presets import WAM_S
from rwam_drake.speed import _synthetic_batch
from rwam_drake.wam import MoTDenoiser, flow_matching_loss, set_torch_threads
ddp = "RANK" in os.environ
set_torch_threads(1 if ddp else int(sys.argv[3]))
B, steps = int(sys.argv[1]), int(sys.argv[2])
cfg = WAM_S(state_dim=72, action_dim=43, action_space="joint_targets")
W = cfg.window
batch = _synthetic_batch(cfg, B, W, torch.Generator().manual_seed(0))  # the benchmark's own batch
torch.manual_seed(0); m = MoTDenoiser(cfg); opt = torch.optim.AdamW(m.parameters(), lr=1e-3)
net = m
if ddp:
    import torch.distributed as dist
    dist.init_process_group("gloo")
    net = torch.nn.parallel.DistributedDataParallel(m)
if os.environ.get("COMPILE"):
    net = torch.compile(net)
ts = []
for s in range(steps + 3):
    t = time.perf_counter()
    loss, _ = flow_matching_loss(net, batch, torch.Generator().manual_seed(s), cfg)
    opt.zero_grad(set_to_none=True); loss.backward(); opt.step()
    ts.append(time.perf_counter() - t)
if not ddp or dist.get_rank() == 0:
    print(f"{'ddp x2' if ddp else 'single'}{' compiled' if os.environ.get('COMPILE') else ''} batch {B}: median step {st.median(ts[3:]):.3f} s", flush=True)
