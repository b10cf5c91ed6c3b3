"""Sect. 3.4 of the paper, the tactics: the Def. 6 strategies and their virtual tracking points
(Fig. 6 a-e), relay planning (Fig. 1b and Theorem 1 over a longer horizon), the action set of
eq. (26) and the safe choice among it, the safety layer every command passes, search when tracks go
stale, and the strategy policy that flies Sect. 3.1-3.4 without learning."""
