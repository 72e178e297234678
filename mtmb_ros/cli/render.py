"""``mtmb render`` and ``mtmb archive-figure``: look at episodes and archives (core: :mod:`mtmb_ros.viz`).

``mtmb render --situation-seed S --situation I --hands right|both --command X Z [X Z] --out DIR`` simulates
that episode in this process with the same evaluator as the experiments (no ROS) and writes
``DIR/snapshot_<t>.png`` at the fault, the first wall contact and the end, ``DIR/episode.mp4`` and
``DIR/render.json``. ``mtmb render --from RESULTS_DIR --evaluation N`` renders the N-th logged evaluation of
a results folder with that folder's configuration and situations. ``mtmb archive-figure RESULTS_DIR
--situations I,J --out FILE.png`` draws the paper's Fig. 1 for a results folder.
"""

import argparse
import json
import os
import time
from typing import Any, Optional, Sequence, TextIO, Tuple, TYPE_CHECKING

from mtmb_ros.cli.ros_tools import CliError

if TYPE_CHECKING:
    from mtmb_ros.experiment.log_row import LogJson
    from mtmb_ros.experiment.summary import TaskArchive
    from mtmb_ros.qd.archive import EliteJson
    from mtmb_ros.scenario.episode import Evaluator
    from mtmb_ros.scenario.situation import Situation
    from mtmb_ros.viz.render import RenderSummary


def add_parser(sub: Any) -> None:
    """Add ``render`` and ``archive-figure`` to the ``mtmb`` parser."""
    p = sub.add_parser('render', help='simulate one episode and write snapshots (PNG) and a video (MP4)')
    p.add_argument('--situation-seed', type=int, default=None, help='situation seed S (situation I of seed S)')
    p.add_argument('--situation', type=int, default=None, help='situation index I')
    p.add_argument('--hands', choices=('right', 'both'), default=None)
    p.add_argument('--command', dest='values', type=float, nargs='+', metavar='X Z', default=None,
                   help='wall X, Z of the right hand (then of the left hand for both), m')
    p.add_argument('--from', dest='from_dir', metavar='RESULTS_DIR',
                   help='render a logged evaluation of this folder')
    p.add_argument('--evaluation', type=int, default=None, help='with --from: the n of the evaluations.jsonl line')
    p.add_argument('--out', dest='out_dir',
                   help='output folder (default with --from: RESULTS_DIR/render/evaluation_<N>)')
    p.add_argument('--config', help='YAML config file (default: config/default.yaml; with --from: the folder\'s)')
    p.add_argument('--fps', type=float, default=25.0, help='video frames per second of simulated time')
    p.add_argument('--size', default='640x480', help='WIDTHxHEIGHT of the images (even numbers)')
    p.add_argument('--max-time', type=float, default=None, help='end of the episode (s, default f_max)')
    p.add_argument('--no-video', action='store_true', help='snapshots only')

    p = sub.add_parser('archive-figure', help="the paper's Fig. 1: archives as 20 cm boxes beside final postures")
    p.add_argument('results_dir')
    p.add_argument('--situations', default='', help='comma-separated situation ids (default: the first 3)')
    p.add_argument('--out', dest='out_file', required=True, help='PNG file to write')
    p.add_argument('--snapshots', type=int, default=3, help='final postures shown per situation (default 3)')
    p.add_argument('--size', default='320x320', help='WIDTHxHEIGHT of each posture snapshot')


def _size(text: str) -> Tuple[int, int]:
    from mtmb_ros.viz.render import parse_size
    try:
        return parse_size(text)
    except ValueError as e:
        raise CliError(str(e)) from None


def cmd_render(args: argparse.Namespace) -> int:
    """mtmb render ...: simulate, record, render; print what was written."""
    from mtmb_ros.viz import gl
    size = _size(args.size)
    if not args.fps > 0 or args.fps > 1000:
        raise CliError(f'--fps must be in (0, 1000], got {args.fps:g}')
    if args.from_dir:
        if args.evaluation is None:
            raise CliError('--from needs --evaluation N (the n of a line of evaluations.jsonl)')
    else:
        missing = [o for o, v in (('--situation-seed', args.situation_seed), ('--situation', args.situation),
                                  ('--hands', args.hands), ('--command', args.values), ('--out', args.out_dir))
                   if v is None]
        if missing:
            raise CliError(f'missing {", ".join(missing)} (or use --from RESULTS_DIR --evaluation N)')
    try:
        backend = gl.select_backend()   # before anything imports PyOpenGL
    except gl.RenderUnavailable as e:
        raise CliError(str(e)) from None
    t0 = time.perf_counter()
    if args.from_dir:
        ev, situation, hands, command, logged = _logged(args)
        out = args.out_dir or os.path.join(args.from_dir, 'render', f'evaluation_{args.evaluation}')
    else:
        from mtmb_ros.experiment.situations import sample_situation
        from mtmb_ros.scenario.command import check_command
        ev = _evaluator(args.config)
        cmd, why = check_command(args.values, args.hands, ev.cfg.scenario)
        if cmd is None:
            raise CliError(f'--command: {why}')
        if args.situation < 0:
            raise CliError('--situation must be >= 0')
        try:
            situation = sample_situation(args.situation, args.situation_seed, ev)
        except RuntimeError as e:
            raise CliError(str(e)) from None
        hands, command, logged, out = args.hands, cmd, None, args.out_dir
    try:
        summary = render_episode(ev, situation, hands, command, out, fps=args.fps, size=size,
                                 max_time=args.max_time, video=not args.no_video, backend=backend)
    except ValueError as e:     # a logged command outside this config's bounds, a max_time before the fault
        raise CliError(str(e)) from None
    _report(args.out, summary, out, time.perf_counter() - t0, logged)
    return 0


def render_episode(ev: 'Evaluator', situation: 'Situation', hands: str, command: Sequence[float], out: str,
                   fps: float = 25.0, size: Tuple[int, int] = (640, 480), max_time: Optional[float] = None,
                   video: bool = True, backend: Optional[str] = None) -> 'RenderSummary':
    """Record and render one episode into ``out``; return the render summary (see render.json)."""
    from mtmb_ros.viz.record import record_episode
    from mtmb_ros.viz.render import render_recording
    t0 = time.perf_counter()
    rec = record_episode(ev, situation, hands, command, fps=fps, max_time=max_time)
    t_sim = time.perf_counter() - t0
    summary = render_recording(rec, out, size=size, video=video, backend=backend)
    summary['seconds']['simulation'] = round(t_sim, 3)
    return summary


def _evaluator(config: Optional[str]) -> 'Evaluator':
    from mtmb_ros.config import load_config
    from mtmb_ros.scenario.episode import Evaluator
    try:
        return Evaluator(load_config(config))
    except (OSError, ValueError) as e:
        raise CliError(f'config: {e}') from None


def _logged(args: argparse.Namespace) -> Tuple['Evaluator', 'Situation', str, Tuple[float, ...], 'LogJson']:
    """Return the evaluator, situation, hands, command and log line of evaluation N of a results folder."""
    from mtmb_ros.experiment.results import LOG, read_json, read_log
    from mtmb_ros.scenario.result import INVALID_COMMAND, WORKER_TIMEOUT
    from mtmb_ros.scenario.situation import situation_from_dict
    folder = args.from_dir
    for f in ('config.yaml', 'situations.json', LOG):
        if not os.path.exists(os.path.join(folder, f)):
            raise CliError(f'{folder} is not a results folder (no {f})')
    ev = _evaluator(args.config or os.path.join(folder, 'config.yaml'))
    rows = [r for r in read_log(os.path.join(folder, LOG)) if r.get('n') == args.evaluation]
    if not rows:
        raise CliError(f'{folder}: no evaluation {args.evaluation} in {LOG}')
    row = rows[0]
    if row.get('status') in (INVALID_COMMAND, WORKER_TIMEOUT):
        raise CliError(f'evaluation {args.evaluation} has status {row["status"]}: nothing to render')
    sits = {s['id']: s for s in read_json(os.path.join(folder, 'situations.json'))}
    if row['situation'] not in sits or sits[row['situation']].get('family') == 'analytic':
        raise CliError(f'evaluation {args.evaluation}: situation {row["situation"]} is not a Talos situation')
    situation = situation_from_dict(sits[row['situation']], ev.cfg.scenario)
    return ev, situation, row['hands'], tuple(row['command']), row


def _report(out: Optional[TextIO], s: 'RenderSummary', folder: str, seconds: float,
            logged: Optional['LogJson']) -> None:
    print(f'{s["status"]} at {s["fitness"]:.3f} s ({s["hands"]} hand{"s" if s["hands"] == "both" else ""}, '
          f'command {", ".join(f"{c:.3f}" for c in s["command"])})', file=out)
    if logged is not None:
        same = logged['status'] == s['status'] and abs(float(logged['fitness']) - s['fitness']) < 1e-6
        print(f'logged: {logged["status"]} at {float(logged["fitness"]):.3f} s'
              + ('' if same else '  (differs: the code or configuration changed since it was logged)'), file=out)
    for snap in s['snapshots']:
        print(f'{os.path.join(folder, snap["file"])}  ({snap["what"]})', file=out)
    if s['video']:
        per = s['seconds']['video'] / max(s['frames'], 1)
        print(f'{os.path.join(folder, s["video"])}  ({s["frames"]} frames at {s["fps"]:g} fps for '
              f'{s["duration"]:.3f} s after the fault; {per * 1000:.0f} ms a frame)', file=out)
    print(f'{os.path.join(folder, "render.json")}  ({s["backend"]}, {seconds:.1f} s in all)', file=out)


def cmd_archive_figure(args: argparse.Namespace) -> int:
    """mtmb archive-figure RESULTS_DIR --situations I,J --out FILE.png."""
    from mtmb_ros.viz import figure, gl
    size = _size(args.size)
    try:
        ids = [int(x) for x in args.situations.split(',') if x.strip()] if args.situations else None
    except ValueError:
        raise CliError(f'--situations must be comma-separated integers, got {args.situations!r}') from None
    if args.snapshots < 0:
        raise CliError('--snapshots must be >= 0')
    try:
        backend = gl.select_backend() if args.snapshots else None
    except gl.RenderUnavailable as e:
        raise CliError(str(e)) from None
    try:
        info = figure.archive_figure(args.results_dir, args.out_file, situations=ids, snapshots=args.snapshots,
                                     size=size, backend=backend)
    except (OSError, ValueError) as e:
        raise CliError(str(e)) from None
    print(f'{args.out_file}: situations {", ".join(str(i) for i in info["situations"])} '
          f'({info["postures"]} final postures)', file=args.out)
    print(json.dumps(info['shown']), file=args.out)
    return 0


COMMANDS = {'render': cmd_render, 'archive-figure': cmd_archive_figure}


def best_elite(archives: Sequence['TaskArchive']) -> Optional[Tuple['TaskArchive', 'EliteJson']]:
    """Return (task, elite) of the highest fitness among ``archives`` (archives.json rows), or None."""
    best: Optional[Tuple[Tuple[float, int], 'TaskArchive', 'EliteJson']] = None
    for t in archives:
        for e in t['elites']:
            key = (e['fitness'], -int(e['evaluation']))
            if best is None or key > best[0]:
                best = (key, t, e)
    return None if best is None else (best[1], best[2])


def render_demo_best(config: Optional[str] = None, since: float = 0.0, out: Optional[TextIO] = None,
                     size: str = '640x480') -> Optional[str]:
    """After ``mtmb demo``: render the best elite of the experiment it ran into ``<results>/render/best``.

    The experiment's folder is the newest one under the config's ``results_root`` written since ``since``.
    Rendering runs in a child process (``mtmb render --from``), after every node has stopped; any failure is
    reported in one line and never changes the demo's outcome. Returns the output folder, or None.
    """
    import glob
    import subprocess
    import sys
    from mtmb_ros import ros_env
    try:
        from mtmb_ros.config import load_config
        from mtmb_ros.experiment.results import read_json
        cfg = load_config(config)
        if cfg.experiment.family != 'talos':
            print(f'\nrender: the {cfg.experiment.family} family has no robot to render', file=out, flush=True)
            return None
        root = cfg.experiment.results_root
        done = [os.path.dirname(p) for p in glob.glob(os.path.join(root, '*', 'summary.json'))
                if os.path.getmtime(p) >= since]
        if not done:
            print(f'\nrender: no results folder under {root} to render', file=out, flush=True)
            return None
        folder = max(done, key=os.path.getmtime)
        best = best_elite(read_json(os.path.join(folder, 'archives.json')))
        if best is None:
            print(f'\nrender: no elite in {folder}: nothing to render', file=out, flush=True)
            return None
        task, elite = best
        target = os.path.join(folder, 'render', 'best')
        argv = ['render', '--from', folder, '--evaluation', str(elite['evaluation']), '--out', target, '--size', size]
        print(f'\n$ mtmb {" ".join(argv)}   (the best elite: task {task["task"]}, {task["hands"]}, '
              f'fitness {elite["fitness"]:.3f} s)', file=out, flush=True)
        child = subprocess.run([sys.executable, '-m', 'mtmb_ros.cli.main'] + argv, env=ros_env.child_env(),
                               capture_output=True, text=True, timeout=900, stdin=subprocess.DEVNULL)
        print((child.stdout + child.stderr).rstrip(), file=out, flush=True)
        if child.returncode != 0:
            print('render: failed (the experiment and its results are complete)', file=out, flush=True)
            return None
        return target
    except Exception as e:      # a render problem never fails the demo
        print(f'\nrender: skipped ({type(e).__name__}: {e})', file=out, flush=True)
        return None
