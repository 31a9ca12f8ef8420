# Each of the paper's six disturbances (Fig. 6) scored alone: LS, HS and OS on the task with that one
# disturbance, randomised per seed within the paper's spans exactly as the `disturbed` condition draws it
# (each disturbance has its own random stream keyed by its name, so seed s draws the same values here and
# in `disturbed`). In `disturbed` every policy safety-stops at disturbance 4, so 5 and 6 are never met there.
# summary.md adds the matrix policy x disturbance (stops k/n, peak force, F_z RMSE inside the window).
# Fields: see vicbench.benchmark.SuiteConfig (unknown keys are rejected).
name: per-disturbance
description: LS vs HS vs OS on each of the paper's six disturbances alone (Fig. 6), 3 seeds.
policies:
  - LS
  - HS
  - name: OS
    params:
      solver: exact
conditions: [1_slow_lift, 2_fast_lift, 3_low_freq_shake, 4_high_freq_shake, 5_human_stop_stroke, 6_human_stop_free]
seeds: 3
env_kwargs: {}
env_ids:
  1_slow_lift: vicbench/TableCleaningDisturbed-v0
  2_fast_lift: vicbench/TableCleaningDisturbed-v0
  3_low_freq_shake: vicbench/TableCleaningDisturbed-v0
  4_high_freq_shake: vicbench/TableCleaningDisturbed-v0
  5_human_stop_stroke: vicbench/TableCleaningDisturbed-v0
  6_human_stop_free: vicbench/TableCleaningDisturbed-v0
condition_kwargs:
  1_slow_lift: {disturbances: [1_slow_lift], params: {randomize_disturbances: true}}
  2_fast_lift: {disturbances: [2_fast_lift], params: {randomize_disturbances: true}}
  3_low_freq_shake: {disturbances: [3_low_freq_shake], params: {randomize_disturbances: true}}
  4_high_freq_shake: {disturbances: [4_high_freq_shake], params: {randomize_disturbances: true}}
  5_human_stop_stroke: {disturbances: [5_human_stop_stroke], params: {randomize_disturbances: true}}
  6_human_stop_free: {disturbances: [6_human_stop_free], params: {randomize_disturbances: true}}
figures: true
workers: 2
