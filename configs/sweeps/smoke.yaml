# A quick look at what a sweep does: OS at two force weights Q against LS, 3 s nominal episodes (the first stroke starts at 1.3 s), one seed.
# Run: vicbench run --sweep smoke
name: smoke
description: OS force weight Q in {800, 3200} and LS, nominal, 3 s episodes, decisions every 10 ticks, 1 seed.
policies:
  - name: OS
    params: {solver: exact}
  - LS
conditions: [nominal]
seeds: 1
env_kwargs:
  max_episode_seconds: 3.0
  decision_every: 10
grid:
  policy.OS.Q: [800.0, 3200.0]
figure: {metric: force_rmse_z, param: policy.OS.Q}
