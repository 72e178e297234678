"""The episodes of ``mtmb demo``: a few real Talos episodes run by a worker over ROS, printed and logged.

Until the optimizer node exists, this is the demo's "small experiment": it samples situations, asks the
worker (``run_episode`` service, result on ``episode_result``) to evaluate a handful of wall contacts on each,
right hand and both hands, and writes ``results/demo/episodes.jsonl``.
"""

import json
import os
import time

COMMANDS = (('right', (0.0, 1.0)), ('right', (0.75, 0.75)), ('right', (-0.5, 1.4)),
            ('both', (0.3, 1.0, 0.6, 1.2)))


def _print_header(out, situations, seed, worker):
    print(f'Talos episodes on {worker} over ROS ({situations} situations, seed {seed}; f_max 10 s)', file=out)
    print(f'{"sit":>3s}  {"hands":5s}  {"command":22s}  {"status":22s}  {"fitness":>7s}  {"cells":10s}  '
          f'{"wall s":>6s}', file=out, flush=True)


def run_over_ros(out, worker, situations=3, seed=0, results_dir='results/demo'):
    """Evaluate COMMANDS on ``situations`` situations through the worker in namespace ``worker``."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from mtmb_ros.nodes import convert
    from mtmb_ros.nodes.episode_client import EpisodeClient, EpisodeError
    from mtmb_ros.scenario.episode import Evaluator
    from mtmb_ros.scenario.situation import sample_situation
    ev = Evaluator()
    os.makedirs(results_dir, exist_ok=True)
    path = os.path.join(results_dir, 'episodes.jsonl')
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('mtmb_demo', context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    try:
        client = EpisodeClient(node, worker)
        client.wait_ready(ex, timeout=60)
        _print_header(out, situations, seed, worker)
        with open(path, 'w') as log:
            for i in range(situations):
                t0 = time.perf_counter()
                s = sample_situation(i, seed, ev)
                print(f'situation {i}: {s.faults}; wall {s.wall.distance:.2f} m, {s.wall.angle:+.2f} rad '
                      f'({s.draws} draw(s), {time.perf_counter() - t0:.1f} s to prepare)', file=out, flush=True)
                for hands, cmd in COMMANDS:
                    r = client.run(ex, convert.situation_to_msg(s), convert.HANDS_TO_MSG[hands], cmd)
                    cells = list(r.cells)
                    row = {'worker': worker, 'episode': r.episode, 'situation': s.describe(), 'hands': hands,
                           'command': list(cmd), 'fitness': r.fitness, 'status': r.status, 'cells': cells,
                           'events': list(r.events), 'wall_time': r.wall_time}
                    log.write(json.dumps(row) + '\n')
                    shown = ','.join(map(str, cells)) or '-'
                    print(f'{i:3d}  {hands:5s}  {",".join(f"{c:+.2f}" for c in cmd):22s}  {r.status:22s}  '
                          f'{r.fitness:7.3f}  {shown:10s}  {r.wall_time:6.2f}', file=out, flush=True)
    except EpisodeError as e:
        print(f'demo: {e}', file=out, flush=True)
        return 1
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    print(f'episodes written to {path}', file=out, flush=True)
    return 0
