"""``mtmb experiment start|status|stop|summary``: drive the optimizer node through its services and topics.

``start --wait`` follows ``experiment_progress`` with a progress bar (tqdm) until the experiment ends, then
prints the summary table of its ``summary.json``.
"""

import argparse
import json
import os
import sys
import time
from typing import Any, Dict, List, Optional, Sequence, TextIO

from mtmb_ros.cli.ros_tools import absolute, call_service, CliError, Session

SUMMARY_COLUMNS = (('algorithm', '{}'), ('seed', '{}'), ('evaluations', '{}'), ('tasks', '{}'),
                   ('tasks_solved_pct', '{:.1f}'), ('solutions_per_solved_task', '{:.2f}'), ('elites', '{}'),
                   ('state', '{}'))


def add_parser(sub: Any) -> None:
    """Add the ``experiment`` command and its verbs to the ``mtmb`` parser."""
    exp = sub.add_parser('experiment', help='start, watch and stop experiments on the optimizer node')
    verbs = exp.add_subparsers(dest='verb', required=True)
    p = verbs.add_parser('start', help='start (or resume, with --results-dir) an experiment')
    p.add_argument('--algorithm', default='', help='mtmb, random, grid or taskwise (default: the config)')
    p.add_argument('--budget', type=int, default=0, help='evaluations (default: the config)')
    p.add_argument('--situations', type=int, default=0, help='sampled situations (default: the config)')
    p.add_argument('--seed', type=int, default=0, help='the algorithm seed (0: the config)')
    p.add_argument('--config', help='YAML file of config sections overriding the optimizer\'s configuration')
    p.add_argument('--set', default='', help='YAML overrides, e.g. "{experiment: {situation_seed: 3}}"')
    p.add_argument('--results-dir', default='', help='folder of the experiment (an existing one is resumed)')
    p.add_argument('--wait', action='store_true', help='show progress until it ends, then the summary')
    _common(p)
    for verb, text in (('status', 'print the optimizer\'s status'), ('stop', 'stop the running experiment')):
        _common(verbs.add_parser(verb, help=text))
    p = verbs.add_parser('summary', help='print the summary table of results folders')
    p.add_argument('folders', nargs='+')


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument('--namespace', default='/', help='namespace of the optimizer node (its services and topics)')
    p.add_argument('--timeout', type=float, default=30.0, help='seconds to wait for the optimizer')


def _overrides(args: argparse.Namespace) -> Dict[str, Any]:
    """Return the config sections of ``--config`` then ``--set`` (the project's one YAML loader)."""
    from mtmb_ros.config import merge, parse_mapping, read_mapping
    try:
        over = read_mapping(args.config) if args.config else {}
        return merge(over, parse_mapping(args.set, '--set'))
    except ValueError as e:
        raise CliError(str(e)) from None


def cmd_start(args: Any) -> int:     # (an argparse.Namespace, or the demo's arguments)
    """mtmb experiment start [--algorithm A] [--budget N] [--situations N] [--seed S] [--wait] ..."""
    from mtmb_interfaces.srv import StartExperiment
    for k in ('budget', 'situations', 'seed'):
        if getattr(args, k) < 0:
            raise CliError(f'--{k} must be >= 0')
    over = _overrides(args)
    req = StartExperiment.Request(algorithm=args.algorithm, budget=args.budget, situations=args.situations,
                                  seed=args.seed, config_yaml=json.dumps(over) if over else '',
                                  results_dir=os.path.abspath(args.results_dir) if args.results_dir else '')
    with Session() as s:
        r = call_service(s, _srv(args, 'start_experiment'), StartExperiment, req, args.timeout)
        if not r.success:
            raise CliError(r.message)
        print(f'experiment {r.experiment_id} started; results in {r.results_dir}', file=args.out, flush=True)
        if not args.wait:
            return 0
        return follow(s, args, r.results_dir)


#: The states of an optimizer whose experiment has ended (its results are written: 'stopping' comes first).
ENDED = ('done', 'failed', 'idle')


def status_of(s: Session, namespace: str, results_dir: str, timeout: float) -> Any:
    """Return the optimizer's status (ExperimentStatus) of the experiment in ``results_dir``.

    Raise CliError if the optimizer answering is busy with another folder: two optimizers of one name on one
    domain share the service, and the answer may be the other one's.
    """
    from mtmb_interfaces.srv import GetStatus
    srv = f'{absolute(namespace).rstrip("/")}/get_status'
    st = call_service(s, srv, GetStatus, GetStatus.Request(), timeout).status
    if st.results_dir != results_dir:
        raise CliError(f"{srv} answers for {st.results_dir or 'no experiment'} ({st.state}), not {results_dir}: "
                       'another optimizer runs on this ROS_DOMAIN_ID (another `mtmb up` or demo?)')
    return st


def follow(s: Session, args: Any, results_dir: str) -> int:
    """Show the progress of the running experiment until it ends; print its summary; return the exit code."""
    from mtmb_interfaces.msg import ExperimentProgress
    from tqdm import tqdm
    last: Dict[str, ExperimentProgress] = {}
    s.node.create_subscription(ExperimentProgress, _srv(args, 'experiment_progress'),
                               lambda m: last.update(msg=m), 10)
    stream = args.out or sys.stdout
    tty = hasattr(stream, 'isatty') and stream.isatty()
    # A terminal gets a live bar; a log file or pipe gets a plain line every 15 s.
    bar = tqdm(total=None, unit='eval', file=stream, dynamic_ncols=True, mininterval=1.0 if tty else 15.0,
               ascii=not tty)
    next_poll = 0.0
    state: Any = None       # the ExperimentStatus the experiment ended with
    try:
        while True:
            s.spin_for(0.2)
            m = last.pop('msg', None)
            if m is not None:
                bar.total = m.budget
                bar.set_postfix_str(f'{m.tasks_solved_pct:.1f}% solved, {m.solutions_per_solved_task:.2f} sol/solved, '
                                    f'{m.evaluations_per_second:.2f} eval/s', refresh=False)
                bar.update(m.evaluations - bar.n)    # update() prints at most once per mininterval
            if time.monotonic() >= next_poll:
                next_poll = time.monotonic() + 2.0
                st = status_of(s, args.namespace, results_dir, args.timeout)
                if st.progress.budget:
                    bar.total = st.progress.budget
                    bar.update(st.progress.evaluations - bar.n)
                if st.state in ENDED:
                    state = st
                    break
    finally:
        bar.close()
    print(state.message if state.message.startswith(state.state) else f'{state.state}: {state.message}',
          file=args.out, flush=True)
    path = os.path.join(results_dir, 'summary.json')
    if os.path.exists(path):
        print_summaries([path], args.out)
        print(f'results: {results_dir} (plots in {os.path.join(results_dir, "plots")})', file=args.out, flush=True)
    return 0 if state.state == 'done' else 1


def _srv(args: Any, name: str) -> str:
    return f'{absolute(args.namespace).rstrip("/")}/{name}'


def cmd_status(args: argparse.Namespace) -> int:
    """mtmb experiment status."""
    from mtmb_interfaces.srv import GetStatus
    from mtmb_ros import msg_yaml
    with Session() as s:
        st = call_service(s, _srv(args, 'get_status'), GetStatus, GetStatus.Request(), args.timeout).status
    print(msg_yaml.msg_to_yaml(st), file=args.out, flush=True)
    return 0


def cmd_stop(args: argparse.Namespace) -> int:
    """mtmb experiment stop."""
    from mtmb_interfaces.srv import StopExperiment
    with Session() as s:
        r = call_service(s, _srv(args, 'stop_experiment'), StopExperiment, StopExperiment.Request(), args.timeout)
    if not r.success:
        raise CliError(r.message)
    print(r.message, file=args.out, flush=True)
    return 0


def print_summaries(paths: Sequence[str], out: Optional[TextIO], err: Optional[TextIO] = None) -> List[str]:
    """Print one row per readable summary.json; return the folders without one (each said on ``err``)."""
    out = out or sys.stdout
    err = err or sys.stderr
    rows: List[List[str]] = []
    missing: List[str] = []
    for p in paths:
        if os.path.isdir(p):
            p = os.path.join(p, 'summary.json')
        try:
            with open(p) as f:
                d = json.load(f)
            if not isinstance(d, dict):
                raise ValueError('not a JSON object')
            rows.append([_cell(fmt, d.get(k, '')) for k, fmt in SUMMARY_COLUMNS])
        except (OSError, ValueError) as e:
            missing.append(p)
            print(f'mtmb: {p}: no readable summary.json ({e})', file=err, flush=True)
    if rows:
        head = [k.replace('solutions_per_solved_task', 'sol/solved').replace('tasks_solved_pct', '% solved')
                for k, _ in SUMMARY_COLUMNS]
        widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
        print('  '.join(h.rjust(w) for h, w in zip(head, widths)), file=out)
        for r in rows:
            print('  '.join(c.rjust(w) for c, w in zip(r, widths)), file=out)
    out.flush()
    return missing


def _cell(fmt: str, value: Any) -> str:
    try:
        return fmt.format(value)
    except (ValueError, TypeError):
        return str(value)


def cmd_summary(args: argparse.Namespace) -> int:
    """mtmb experiment summary FOLDER...: one row per folder with a summary; exit code 1 if one had none."""
    return 1 if print_summaries(args.folders, args.out) else 0


COMMANDS = {'start': cmd_start, 'status': cmd_status, 'stop': cmd_stop, 'summary': cmd_summary}
