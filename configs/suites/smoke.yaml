# A quick end-to-end check: every policy and condition, one seed, short episodes.
name: smoke
description: LS, HS, OS x nominal, disturbed, 1 seed, 5 s episodes, decisions every 10 ticks.
policies:
  - LS
  - HS
  - name: OS
    params:
      solver: exact
conditions: [nominal, disturbed]
seeds: 1
env_kwargs:
  max_episode_seconds: 5.0
  decision_every: 10
workers: 1
figures: true
