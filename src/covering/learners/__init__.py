"""Policy learners: tabular Q-learning here; Fourier-basis Q-learning, DQN and DDPG later."""
