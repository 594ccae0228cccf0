# Profiles compared in docs/dqn.md (merged on top of config/config.yaml by
# benchmarks/bench_train.py --config). Each is the pipeline's `improved` MA-DQN profile
# with the changes listed (as measured then: eval every 20 episodes, no team-spirit delay);
# `improved` itself is the pipeline default.
train:
  profiles:
    own:            # the previous default: each aircraft's own reward only
      base: improved
      ma_dqn:
        eval_every_episodes: 20
        team_spirit: 0.0
        team_spirit_start: 0.0
        team_spirit_fraction: 0.0
    team_ramp:      # team spirit from 0 at the start to 1 at half of training
      base: improved
      ma_dqn:
        eval_every_episodes: 20
        team_spirit: 1.0
        team_spirit_start: 0.0
        team_spirit_fraction: 0.5
