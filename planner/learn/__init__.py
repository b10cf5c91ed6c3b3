"""Sect. 4 of the paper, learning: stage-game equilibria (eq. 23-24, Hu and Wellman 2003), Nash
Q-learning factored into pairwise games and the independent-Q ablation (eq. 22-26), the state
sections and reward (eq. 25, 27-30), and training in the in-process simulator (Sect. 5: 500 cycles
of 80 steps)."""
