"""Sect. 3.3 of the paper, the partition: the planning map (obstacles inflated by d_min and their
visibility graph), the MDA distance and MDA-Voronoi partition (eq. 15-16), and the regions built
on it: sensing regions (Def. 2, eq. 17), maximum reachable regions (Def. 3, eq. 18), extreme
coverage holes (Def. 4) and Theorem 1's coverage bound (eq. 19-21)."""
