"""``mtmb demo``: start the workers and the optimizer, show the graph, run a small experiment, stop everything."""

import argparse
import os
import subprocess
import sys
import time
from typing import Any

from mtmb_ros import ros_env
from mtmb_ros.cli.launch_plan import pin_optimizer_to_plan
from mtmb_ros.cli.launcher import launcher_from_args


def demo_config_path() -> str:
    """``config/demo.yaml`` of the source tree or of the installed package."""
    from mtmb_ros.config import default_config_path
    return os.path.join(os.path.dirname(default_config_path()), 'demo.yaml')


def cmd_demo(args: argparse.Namespace) -> int:
    """mtmb demo: start the workers and the optimizer, show the graph, run a small experiment, stop everything.

    The experiment is the ``experiment`` section of the config (``config/demo.yaml`` by default): it runs
    through the optimizer's ``start_experiment`` service, with progress from ``experiment_progress``, and
    writes its results folder (log, archives, summary, plots).
    """
    from mtmb_ros.cli import experiment, ros_tools
    if not args.config:
        args.config = demo_config_path()
    launcher, skipped = launcher_from_args(args)
    if skipped:
        launcher.say(f"not started (no such node yet): {', '.join(skipped)}")
    pin_optimizer_to_plan(launcher.specs)     # a demo is reproducible: only its own workers
    outcome = {'code': 0}

    def show(_launcher: Any) -> None:
        out = launcher.out
        expect = [f for spec in launcher.specs for n in spec.expected() for f in ('--wait-for', n)]
        for argv in (['node', 'list'], ['topic', 'list', '-t'], ['service', 'list', '-t', '--no-parameter-services']):
            # In a process of its own, as a user would type it (a fresh participant discovers the whole graph).
            print(f'\n$ mtmb {" ".join(argv)}', file=out, flush=True)
            done = subprocess.run([sys.executable, '-m', 'mtmb_ros.cli.main'] + argv + expect
                                  + ['--spin-time', '20'], env=ros_env.child_env(),
                                  capture_output=True, text=True, timeout=60)
            print((done.stdout + done.stderr).rstrip(), file=out, flush=True)
        optimizers = [spec for spec in launcher.specs if spec.executable == 'optimizer_node']
        if not optimizers:
            launcher.say('no optimizer_node in the plan: nothing to run')
            outcome['code'] = 1
            return
        print('\n$ mtmb experiment start --wait   (the experiment section of '
              f'{os.path.relpath(args.config)})', file=out, flush=True)
        try:
            outcome['code'] = experiment.cmd_start(_Args(
                out=out, algorithm='', budget=0, situations=0, seed=0, config=None, set='', results_dir='',
                wait=True, namespace=optimizers[0].namespace, timeout=60.0))
        except ros_tools.CliError as e:
            print(f'mtmb: error: {e}', file=out, flush=True)
            outcome['code'] = 1
    started = time.time()
    code = launcher.run(duration=0.0, on_ready=show)
    if outcome['code'] == 0:        # then render the best solution found (guarded: never fails the demo)
        from mtmb_ros.cli.render import render_demo_best
        render_demo_best(args.config, since=started, out=launcher.out)
    return code or outcome['code']


class _Args:
    def __init__(self, **kw: Any) -> None:
        self.__dict__.update(kw)
