"""Cost of one control step, per QP backend, against the physics alone, measured side by side in one run.

For each backend (OSQP with the default scaling, OSQP with its own scaling at every step, ProxQP): median
microseconds per control step over repeated blocks of an episode (a sampled faulted situation, right hand sent
to the wall), split into Pinocchio (model update), QP build, QP solve and physics (MuJoCo), the stop-rule checks
of an episode (contacts, the controller model's spheres, the height gap; included in the step; the sphere check
and the robot-mesh detection pass are also timed alone), and the loop around them (what is left of the step);
the physics-only loop (same model, time step and substeps, no controller); their ratio; and the real-time
factor (simulated time / wall time). One JSON line per backend. The ratio is the median over repeats of each
repeat's controlled block against the same repeat's physics-only block (run right after the OSQP block;
``ratio_of_medians`` divides the medians instead): the shared machine's speed drifts by tens of percent over
seconds.
The physics-only loop replays the servo targets that the controller sent in the same block (so the robot
makes the same motion and the same contacts: the ratio is the controller's cost on top of the same physics);
the table also shows the loop with the targets held at the fault-time pose (a robot standing still, cheaper
to simulate), and the ratio to it.
Usage: python bench/control_step.py [--steps 1000] [--repeats 15] [--situation 2] [--seed 0]
"""

import argparse
import json
import time

import numpy as np

from mtmb_ros.config import load_config
from mtmb_ros.experiment.situations import sample_situation
from mtmb_ros.scenario.episode import Evaluator
from mtmb_ros.sim import simulator as simmod


def physics_only(sim, snapshot, ctrl, steps):
    """Physics with the servo targets held at ``ctrl``."""
    sim.load(snapshot, ctrl=ctrl)
    t0 = time.perf_counter()
    for _ in range(steps):
        sim.step()
    return (time.perf_counter() - t0) / steps


def physics_replay(sim, snapshot, targets):
    """Physics with the recorded servo targets of a controlled block, one row per step."""
    sim.load(snapshot, ctrl=targets[0])
    t0 = time.perf_counter()
    for u in targets:
        sim.set_targets(u)
        sim.step()
    return (time.perf_counter() - t0) / len(targets)


def controlled(ev, sim, situation, steps, target, record=None):
    """Time ``steps`` control periods: controller, physics and the stop-rule checks an episode makes."""
    ctl = ev.ctl
    # The sphere check runs in an episode only under the model_spheres rule set (see spheres_cost for its cost).
    spheres = ev.model_spheres() if ev.cfg.scenario.stop_rules == 'model_spheres' else None
    ctl.set_state(situation.snapshot.controller)
    sim.load(situation.snapshot.robot, ctrl=ctl.joint_positions())
    ctl.set_hand_target('right', target)
    ctl.timing[:] = 0.0
    ctl.profile = True
    t_phys = t_rules = 0.0
    t0 = time.perf_counter()
    for k in range(steps):
        if not ctl.step():
            raise RuntimeError(f'{ctl.cfg.backend}: the QP failed at step {k}')
        u = ctl.joint_positions()
        if record is not None:
            record[k] = u
        sim.set_targets(u)
        t1 = time.perf_counter()
        sim.step()
        t2 = time.perf_counter()
        t_phys += t2 - t1
        # The checks of SimulationSide.advance: contacts, the model's spheres, the height gap.
        sim.contact_event()
        if spheres is not None:
            spheres.first_collision(u)
        simmod.height_mismatch(sim, ctl)
        t_rules += time.perf_counter() - t2
    total = (time.perf_counter() - t0) / steps
    ctl.profile = False
    pin_, build, solve = ctl.timing / steps
    return total, pin_, build, solve, t_phys / steps, t_rules / steps


def spheres_cost(ev, targets):
    """Median microseconds of the model-sphere check on the recorded targets (the model_spheres rule's cost)."""
    spheres = ev.model_spheres()
    t0 = time.perf_counter()
    for u in targets:
        spheres.first_collision(u)
    return (time.perf_counter() - t0) / len(targets)


def meshes_cost(ev, situation, targets):
    """Return the microseconds per step of the robot-mesh detection pass on the recorded motion.

    It is the robot_meshes rule's cost without physical self-contacts.
    """
    sim = simmod.Simulator(ev.cfg.sim, situation.faults, detect_self=True)
    sim.set_wall(situation.wall)
    sim.load(situation.snapshot.robot, ctrl=targets[0])
    spent = 0.0
    for u in targets:
        sim.set_targets(u)
        sim.step()
        t0 = time.perf_counter()
        sim.detected_self_contacts()
        spent += time.perf_counter() - t0
    return spent / len(targets)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=1000)
    ap.add_argument('--repeats', type=int, default=15)
    ap.add_argument('--situation', type=int, default=2)
    ap.add_argument('--seed', type=int, default=0)
    args = ap.parse_args(argv)
    variants = {'osqp': {}, 'osqp/es': {'qp_scaling': 'every_step'}, 'proxqp': {'backend': 'proxqp'}}
    evs = {b: Evaluator(load_config(overrides={'controller': v})) for b, v in variants.items()}
    sit = sample_situation(args.situation, args.seed, evs['osqp'])
    target = sit.wall.to_world(0.0, 1.0, evs['osqp'].cfg.scenario.target_offset)
    dt = evs['osqp'].cfg.sim.control_dt
    rows = {b: [] for b in evs}
    phys, held, sph, mesh = [], [], [], []
    targets = np.zeros((args.steps, evs['osqp'].desc.n_joints))
    for _ in range(args.repeats):     # interleaved, so that machine load hits every variant alike
        for b, ev in evs.items():
            sim = ev.simulator(sit.faults)
            sim.set_wall(sit.wall)
            rows[b].append(controlled(ev, sim, sit, args.steps, target, targets if b == 'osqp' else None))
            if b == 'osqp':           # the replay right after the block it replays (the ratio pairs them)
                sim = evs['osqp'].simulator(sit.faults)
                sim.set_wall(sit.wall)
                phys.append(physics_replay(sim, sit.snapshot.robot, targets))
        sim = evs['osqp'].simulator(sit.faults)
        sim.set_wall(sit.wall)
        held.append(physics_only(sim, sit.snapshot.robot, sit.snapshot.robot.q, args.steps))
        sph.append(spheres_cost(evs['osqp'], targets))
        mesh.append(meshes_cost(evs['osqp'], sit, targets))
    p_us = float(np.median(phys)) * 1e6
    h_us = float(np.median(held)) * 1e6
    print(f'situation {sit.id} (seed {args.seed}): {sit.faults}; {args.steps} steps x {args.repeats} repeats, '
          f'control {dt * 1e3:g} ms, physics {evs["osqp"].cfg.sim.timestep * 1e3:g} ms')
    print(f'{"backend":8s} {"us/step":>8s} {"pinocchio":>9s} {"QP build":>9s} {"solve":>8s} {"physics":>8s} '
          f'{"rules":>6s} {"loop":>5s} {"ratio":>6s} {"RT x":>6s}')
    pad = f'{"":>9s} {"":>9s} {"":>8s}'
    print(f'{"physics":8s} {p_us:8.0f} {pad} {p_us:8.0f} {"":>6s} {"":>5s} {1.0:6.2f} {dt * 1e6 / p_us:6.1f}'
          f'  (replayed targets)')
    print(f'{"held":8s} {h_us:8.0f} {pad} {h_us:8.0f} {"":>6s} {"":>5s} {p_us / h_us:6.2f} {dt * 1e6 / h_us:6.1f}'
          f'  (targets held: the robot standing still)')
    s_us = float(np.median(sph)) * 1e6
    print(f'{"spheres":8s} {s_us:8.0f} {"":>9s} {"":>9s} {"":>8s} {"":>8s} {s_us:6.0f} {s_us / p_us:6.2f}'
          f'  (the model_spheres rule\'s check alone: add it under that rule set; rules = {sit_rules(evs)})')
    m_us = float(np.median(mesh)) * 1e6
    print(f'{"meshes":8s} {m_us:8.0f} {"":>9s} {"":>9s} {"":>8s} {"":>8s} {m_us:6.0f} {m_us / p_us:6.2f}'
          f'  (the robot_meshes rule\'s detection pass alone, without self-contacts: add it under that rule set)')
    out = []
    for b, r in rows.items():
        med = np.median(np.array(r), axis=0) * 1e6
        us = float(med[0])
        loop = us - float(med[1:].sum())        # the step's own loop: outputs, targets, calls
        # The machine's speed drifts over seconds: each repeat's controlled block against the same repeat's
        # physics-only block (run right after the OSQP block), then the median of those ratios.
        ratio = float(np.median([x[0] / y for x, y in zip(r, phys)]))
        print(f'{b:8s} {us:8.0f} {med[1]:9.0f} {med[2]:9.0f} {med[3]:8.0f} {med[4]:8.0f} {med[5]:6.0f} {loop:5.0f} '
              f'{ratio:6.2f} {dt * 1e6 / us:6.1f}  (x{us / h_us:.2f} the held loop)')
        out.append({'bench': 'control_step', 'backend': b, 'config': variants[b], 'us_per_step': round(us, 1),
                    'loop_us': round(loop, 1), 'repeats': args.repeats,
                    'physics_us_per_step': round(p_us, 1), 'ratio': round(ratio, 2),
                    'ratio_of_medians': round(us / p_us, 2),
                    'physics_held_us_per_step': round(h_us, 1), 'ratio_held': round(us / h_us, 2),
                    'realtime_factor': round(dt * 1e6 / us, 2), 'pinocchio_us': round(float(med[1]), 1),
                    'qp_build_us': round(float(med[2]), 1), 'solve_us': round(float(med[3]), 1),
                    'sim_us': round(float(med[4]), 1), 'stop_rules_us': round(float(med[5]), 1),
                    'spheres_us': round(s_us, 1), 'meshes_us': round(m_us, 1), 'stop_rules': sit_rules(evs)})
    for o in out:
        print(json.dumps(o))


def sit_rules(evs):
    return evs['osqp'].cfg.scenario.stop_rules


if __name__ == '__main__':
    main()
