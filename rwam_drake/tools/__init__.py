"""Commands a task author uses: python -m rwam_drake.tools.<name> (expert_eval, plan_check, replay,
draw_diagrams, probe, train_codec, train_vision). No command imports another."""
