"""Sect. 5 of the paper, simulation: what a policy sees at a decision step (snapshot), the policy
interface and the catalogue of policies (passive baseline, strategy, route-oracle, Nash-Q, IQL),
the in-process simulator, and the metrics (tracking loss, escape probability of Def. 5)."""
