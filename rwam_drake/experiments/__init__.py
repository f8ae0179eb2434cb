"""The paper's experiments and diagnostics: python -m rwam_drake.experiments.<name> (ablate, ablate_window, attribution,
compare, hand_tracks, grasp_tolerance, imagine, loop_bench, offline_eval, bench). No command imports another."""
