"""A dispatcher of one's own: each aircraft flies the busiest route it can reach."""

import numpy as np


class BusiestRoute:
    def __init__(self, instance, seed=None):
        self.inst = instance

    def reset(self, placement):
        pass

    def act(self, t, location, battery_kwh, demand_t):
        inst, left = self.inst, np.array(demand_t)
        actions = np.zeros(len(location), dtype=np.int64)  # 0: recharge
        for i, (here, kwh) in enumerate(zip(location, battery_kwh, strict=True)):
            reach = inst.feasible[here] & (inst.energy_kwh[here] <= kwh)
            to = int(np.argmax(np.where(reach, left[here], -1)))
            if reach[to] and left[here, to] > 0:  # requests waiting: fly them
                actions[i] = to
                left[here, to] -= min(left[here, to], inst.capacity)
            elif kwh >= inst.battery_kwh:  # nothing to fly and a full battery: wait
                actions[i] = here
        return actions


def make(instance, seed):
    return BusiestRoute(instance, seed)
