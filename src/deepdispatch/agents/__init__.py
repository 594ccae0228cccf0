"""DQN dispatchers (stable-baselines3): MA-DQN (shared Q-network, sequential decisions)
and SA-DQN (joint action). See :mod:`deepdispatch.agents.train` and
:mod:`deepdispatch.agents.profiles`."""
