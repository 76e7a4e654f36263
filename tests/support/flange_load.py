"""What MuJoCo's model puts on the flange, for tests of the controller's own tool model."""
import numpy as np

from binpick.robot import RX60


def flange_load_F(m, d, link6: int) -> np.ndarray:
    """(m, m c) in F of every body on the flange beyond link 6's own primitives, from MuJoCo's model."""
    R_WF, p_WF = d.xmat[link6].reshape(3, 3), d.xpos[link6]
    total = np.zeros(4)
    for b in range(m.nbody):
        a = b
        while a not in (0, link6):
            a = m.body_parentid[a]
        if a == link6:
            total += m.body_mass[b] * np.r_[1.0, R_WF.T @ (d.xipos[b] - p_WF)]
    return total - RX60.links[6].phi[:4]
