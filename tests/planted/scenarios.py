"""Small scenario TOML texts shared by the oracle's tests (N = 3..4, short horizons)."""
from pathlib import Path

#: N = 4, complete graph, cubic field, ASP with lambda = 0.5 (so a missing lambda would show)
STATIC_N4 = """
[scenario]
name = "planted_static_n4"
[model]
field = "cubic"
policy = "asp"
potential = "quadratic"
d_nom = 2.0
lambda = 0.5
k_f = 1.0
[graph]
kind = "complete"
[initial]
x = [0.0, 1.0, 2.0, 0.5]
y = [0.0, 1.0, -1.0, 2.0]
theta = [0.0, 0.5, 1.0, -1.0]
[run]
t_end = 1.0
samples = 101
"""

#: N = 3, path graph, quadratic field, log barrier (r = 8)
PATH_N3 = """
[scenario]
name = "planted_path_n3"
[model]
field = "quadratic"
policy = "asp"
potential = "log_barrier"
d_nom = 2.0
lambda = 0.7
k_f = 1.0
r = 8.0
[graph]
kind = "edges"
edges = [[0, 1], [1, 2]]
[initial]
x = [0.0, 1.2, 2.5]
y = [0.2, -0.3, 0.4]
theta = [0.3, -1.0, 2.0]
[run]
t_end = 0.5
samples = 26
"""

#: N = 4, radius graph r = 6, quadratic field, fixed policy, log barrier
RADIUS_N4 = """
[scenario]
name = "planted_radius_n4"
[model]
field = "quadratic"
policy = "fixed"
potential = "log_barrier"
d_nom = 2.0
lambda = 0.5
k_f = 1.0
r = 6.0
[graph]
kind = "radius"
[initial]
x = [0.0, 1.5, 3.2, 0.8]
y = [0.0, 0.4, -0.3, 1.3]
theta = [0.0, 1.0, -2.0, 2.5]
[run]
t_end = 0.5
samples = 11
"""


#: N = 4, complete graph, quadratic field, ASP (lambda = 0.5) for fixed-step robot code: every planted
#: implementation stays bounded with Euler and RK4 at dt = 0.033 over the horizon (on the cubic field
#: the missing 1/N_i makes Euler at 0.033 blow up within 7 steps)
ROBOT_N4 = """
[scenario]
name = "planted_robot_n4"
[model]
field = "quadratic"
policy = "asp"
potential = "quadratic"
d_nom = 2.0
lambda = 0.5
k_f = 1.0
[graph]
kind = "complete"
[initial]
x = [0.0, 1.0, 2.0, 0.5]
y = [0.0, 1.0, -1.0, 2.0]
theta = [0.0, 0.5, 1.0, -1.0]
d = 2.5
[run]
t_end = 0.99
samples = 100
"""


def write(directory, text: str, name: str) -> Path:
    path = Path(directory) / f"{name}.toml"
    path.write_text(text)
    return path
