# Profiles of the speed study in docs/dqn.md (merged on top of
# config/config.yaml by benchmarks/bench_train.py --config): `improved` with fewer,
# larger gradient steps at the same number of sampled transitions per env decision.
train:
  profiles:
    tf8:            # train every 8 decisions on minibatches of 256 (half the gradient steps)
      base: improved
      ma_dqn: {train_freq: 8, batch_size: 256}
      sa_dqn: {train_freq: 8, batch_size: 256}
    tf16:           # every 16 decisions on minibatches of 512 (a quarter of the steps)
      base: improved
      ma_dqn: {train_freq: 16, batch_size: 512}
      sa_dqn: {train_freq: 16, batch_size: 512}
