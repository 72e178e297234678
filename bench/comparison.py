#!/usr/bin/env python3
r"""The paper's comparison in the paper's regime: every algorithm, replication and stop-rule set, resumable.

    .venv/bin/python bench/comparison.py --config config/comparison.yaml --out results/comparison --jobs 2
    .venv/bin/python bench/comparison.py --out results/comparison --report-only \
        --publish results/published/comparison

The campaign (mtmb_ros/studies/comparison/campaign.py): the situations are drawn once (valid under every rule set of
``compare.rule_sets``), then the experiments run in a pool of ``--jobs`` processes, each the paper's sequential
loop in-process (no ROS: the nodes run the same episodes, bench/ros_overhead.py). Random and grid search
simulate each episode once for every rule set. Run it again on the same ``--out`` to resume: finished
experiments are skipped, a stopped one replays its log. ``--hours`` stops taking new experiments after that
many hours (a running one is stopped at its next episode and resumes next time). Then, or with
``--report-only`` (no simulation), the report of what is finished: ``comparison-<rule set>.json`` / ``.md`` /
``.png`` and the per-task table (mtmb_ros/studies/comparison/campaign_report.py); ``--publish DIR`` copies them with
each started experiment's summary and gzipped log, and ``--restore DIR`` recreates a campaign from such a
folder (on a fresh clone: ``--restore results/published/comparison``) before it resumes.
"""

import argparse
import multiprocessing
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))


def parse():
    p = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    p.add_argument('--config', default=os.path.join(os.path.dirname(HERE), 'config', 'comparison.yaml'))
    p.add_argument('--out', default='results/comparison', help='folder of the campaign (resumed if it exists)')
    p.add_argument('--jobs', type=int, default=2, help='experiments run at once (one process each)')
    p.add_argument('--hours', type=float, default=None, help='stop taking new experiments after this long')
    p.add_argument('--report-only', action='store_true', help='simulate nothing: report what is finished')
    p.add_argument('--stability', action='store_true',
                   help='re-run the finished experiments\' solutions with compare.stability_time (also done once '
                        'every experiment is finished)')
    p.add_argument('--publish', default=None, metavar='DIR', help='also copy the report and the logs into DIR')
    p.add_argument('--restore', default=None, metavar='DIR',
                   help='first recreate what --out lacks from a published folder (campaign.json and the logs)')
    return p.parse_args()


def _initializer(stop_at):
    """Make this pool process die with the bench and stop its experiments at the first episode after ``stop_at``.

    An orphaned worker would go on appending to an experiment's log while a resumed campaign writes it too.
    """
    from mtmb_ros.studies.comparison import campaign
    from mtmb_ros.procs import die_with_parent
    die_with_parent()
    campaign.STOP_AT = stop_at


def main():
    args = parse()
    from mtmb_ros.studies.comparison import campaign
    out = os.path.abspath(args.out)
    if args.restore:
        from mtmb_ros.studies.comparison import campaign_report
        restored = campaign_report.restore(os.path.abspath(args.restore), out)
        print(f'comparison: {len(restored)} experiment log(s) restored from {args.restore}', flush=True)
    if args.report_only and not os.path.exists(os.path.join(out, campaign.CAMPAIGN)):
        print(f'comparison: {out} holds no campaign ({campaign.CAMPAIGN})', file=sys.stderr)
        return 1
    camp = campaign.create_or_load(out, None if args.report_only else args.config)
    if not args.report_only:
        t0 = time.time()
        stop_at = t0 + 3600 * args.hours if args.hours else None
        size = campaign.estimate(out, campaign.settings(camp), args.jobs)
        print(f"comparison: {size['planned_episodes']} episodes planned, {size['episodes_left']} left"
              + ('' if size['mean_episode_s'] is None else f", {size['mean_episode_s']:.2f} s each so far: about "
                 f"{size['hours_left']:.1f} h on {args.jobs} processes"), flush=True)
        prov = campaign.record_run(out, args.jobs, size)
        ctx = multiprocessing.get_context('spawn')      # fresh processes: no inherited MuJoCo or numba state
        with ctx.Pool(args.jobs, initializer=_initializer, initargs=(stop_at,)) as pool:
            camp = campaign.ensure_situations(out, camp, pool.imap)
            todo = [j for j in campaign.plan(campaign.settings(camp))
                    if not all(campaign.is_done(f) for f in j.folders(out))]
            print(f'comparison: {len(todo)} experiment(s) to run or resume in {out}', flush=True)
            for r in pool.imap_unordered(campaign.run_job, [(out, camp, j) for j in todo]):
                print(f"{r['job']}: {r['state']}, {r['simulated']} episodes in {r['minutes']:.1f} min", flush=True)
                campaign.record_elapsed(out, prov, time.time() - t0)
            finished = all(campaign.is_done(f) for j in campaign.plan(campaign.settings(camp)) for f in j.folders(out))
            if args.stability or finished:
                from mtmb_ros.studies.comparison import campaign_report, campaign_stability
                done = campaign_report.finished(out, camp)
                for rule, st in campaign_stability.check(out, camp, done, pool.imap).items():
                    print(f'stability under {rule}: ' + ', '.join(
                        f"{a} {d['fell']}/{d['rerun']} fell" for a, d in st['by_label'].items()), flush=True)
        campaign.record_elapsed(out, prov, time.time() - t0)
    from mtmb_ros.studies.comparison import campaign_report
    campaign_report.report(out, camp, publish=args.publish)
    return 0


if __name__ == '__main__':
    sys.exit(main())
