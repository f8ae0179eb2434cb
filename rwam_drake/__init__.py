"""rwam_drake: Rolling-WAM (rolling video-action denoising) as a Drake systems-diagram controller
for a simulated Unitree G1 humanoid with Dex3 hands.

Layout: ``rwam_drake.wam`` is the Drake-free torch core (schedule, sampler, model, loss);
``rwam_drake.robots`` loads the G1 into Drake and Pinocchio; ``rwam_drake.systems`` holds the Drake
LeafSystems; ``rwam_drake.tasks`` the task scenes; ``evaluation`` / ``training`` the libraries behind the commands.
The user's commands are ``simulate``, ``collect``, ``train`` and ``evaluate``; ``rwam_drake.tools`` holds the
task author's, ``rwam_drake.experiments`` the paper's experiments.
"""
import os

# Nothing leaves loopback: any LCM object pydrake creates stays in-process.
os.environ.setdefault("LCM_DEFAULT_URL", "memq://")
# Deterministic: without it MKL's matmuls round by their buffers' memory alignment on some CPUs (an AVX2 EPYC:
# the same joint-WAM cycle differed by 3e-5 between two runs in one process). STRICT keeps MKL's fastest
# branch for the CPU; it is read when MKL starts, so this must come before torch's first product.
os.environ.setdefault("MKL_CBWR", "AUTO,STRICT")

__version__ = "0.1.0"
