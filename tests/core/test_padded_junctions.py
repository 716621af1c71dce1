"""Junctions of different sizes in one network: each junction's row of ``int_appr`` /
``int_box`` is -1 padded to the widest, and no kernel reads the padding as an approach or a cell
(a -1 index would read the network's last approach)."""

from __future__ import annotations

import numpy as np
import pytest

from core.config import Scenario
from core.controllers import registry
from core.network import Network
from core.network import synthetic
from core.simulation import Simulation


def t_beside_cross() -> Network:
    return Network.from_description(synthetic.t_beside_cross())


@pytest.mark.parametrize("controller", ["soc", "soc2", "socm", "soc2m", "sotl", "maxpressure"])
def test_vehicles_at_the_networks_last_approach_weigh_nothing_at_a_padded_junction(controller):
    """Vehicles only on the last approach of the network (the cross's), far from the T: the T,
    whose padded row would read that approach at a -1, sees no traffic: every cost it computes
    is 0 and it never switches for them."""
    net = t_beside_cross()
    a = net.arrays
    assert (a.int_appr[0] < 0).sum() == 1 and (a.int_appr[1] >= 0).all()     # the T's row has one pad
    last = len(a.appr_int) - 1
    assert a.appr_int[last] == 1
    assert net.action_names == ("stage0", "stage1", "stage2") and net.arrays.int_n_actions.tolist() == [3, 2]
    vsn = {"detection": "vsn"} if registry.get(controller).uses_detection else {}   # it sees the placed vehicles
    sim = Simulation(Scenario(q=0, controller=controller, duration_s=30, record_decisions=True, stages="lead-lefts",
                              keep_clear="cell", **vsn), network=net)
    lane, first = int(a.appr_lane[last]), int(a.appr_first[last])
    for k in range(7, 0, -1):                     # at the far end of its 25-cell link: 5 s cannot bring them to the T
        sim.place_vehicle(lane, first + k, vel=0)
    action0 = int(sim.world.sig.action[0])
    sim.step(5)
    dec = sim.world.dec
    if controller.startswith("soc"):
        assert dec.n_decisions[0] > 0
        assert np.all(dec.cost_lo[0] == 0) and np.all(dec.cost_hi[0] == 0), (dec.cost_lo[0], dec.cost_hi[0])
    assert sim.world.sig.action[0] == action0 and sim.world.sig.switches[0] == 0
