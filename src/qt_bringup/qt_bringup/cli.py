"""``./qt`` subcommands (the shell script has already set the workspace up).

  demo [--out DIR]      the headline scenario (pursuit_demo), recorded, with its report
  test [PYTEST ARGS]    the test suite
  run SCENARIO [--seed N] [--preset NAME] [--out DIR] [--live [PORT]]
               [--realtime | --strict-realtime [--priority P]] [--set NODE.PARAM=VALUE ...]
  scenarios             the scenario library: what each flies and the outcome it states
  sweep SPEC [--out DIR] [--workers N | --engine dask --scheduler ADDRESS]
                        fly a scenario over a grid of values (docs/SWEEPS.md); resumable
  dask scheduler|worker ...
                        Dask's own commands in this environment (a sweep cluster's processes)
  bench [NAME]          benchmarks, JSON on stdout
  bag recover BAG       rebuild a bag whose recorder died (index, metadata.yaml)
  replay RUN --node NODE [--set NODE.PARAM=VALUE ...]
                        play a run's inputs of one node into a new process of it and
                        compare what it publishes with the recording (exit 0: identical)
  fixtures [regenerate [NAME ...]]
                        the replay fixtures of bags/fixtures/; fly them again on purpose
  node list | topic list [-t] | topic echo TOPIC [--once] [--field F] | topic hz TOPIC
  param list NODE | param get NODE NAME | param set NODE NAME VALUE   [--domain D]
                        ros2-like tools on a running graph (qt_bringup.live)
  teleop [--domain D] [--start X Y Z] [--heading DEG] [--step M] [--turn DEG] [--rate HZ]
                        DrEAM at the keyboard: move the virtual drone, see the phantom
  bag info BAG          a bag's duration, topics, types and counts
  bag play BAG [--rate R] [--topics T ...] [--clock] [--live [PORT]] [--domain D]
                        publish a bag's messages again (recorded QoS, pace and stamps)
  report BAG [BAG ...] [--out DIR] [--after T]
                        report of recorded runs: report.md with its plots, and report.html,
                        one self-contained page (figures embedded, no network needed)
  report SWEEP_DIR [--out DIR]
                        comparison of a sweep's runs: a plot per axis, first failing values
"""
import argparse
import datetime
import itertools
import os
import signal
import subprocess
import sys

from qt_bringup.criteria import describe
from qt_bringup.domains import DomainError
from qt_bringup.live import LiveError
from qt_bringup.live_view import DEFAULT_PORT, LOCALHOST, port_problem
from qt_bringup.scenario import (DEFAULT_PRESET, ScenarioError, library, load_scenario,
                                 preset_parameters)
from qt_bringup.scheduling import FLIGHT_PRIORITY, MAX_PRIORITY

ROOT = os.environ.get('QT_ROOT') or os.getcwd()
DEMO_SCENARIO = 'pursuit_demo'
MAX_TEST_WORKERS = 4  # pytest-xdist workers of the suite; each flies one graph at a time


def default_out_dir(name):
    """A new directory bags/<name>-<time>, with -2, -3, ... when runs start in the same second
    (made here, so that two runs never pick the same one)."""
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    base = os.path.join(ROOT, 'bags', f'{name}-{stamp}')
    os.makedirs(os.path.dirname(base), exist_ok=True)
    for count in itertools.count(1):
        path = base if count == 1 else f'{base}-{count}'
        try:
            os.mkdir(path)
        except FileExistsError:
            continue
        return path


def report_lines(summary):
    """A short human-readable report of a run summary."""
    preset = summary.get('preset', DEFAULT_PRESET)
    preset = '' if preset == DEFAULT_PRESET else f', preset {preset}'
    lines = [f"scenario {summary['scenario']} (seed {summary['seed']}{preset}): "
             f"{summary['outcome']}",
             f"  bag: {summary['bag']}"]
    for key, label in (('simulated_time', 'simulated time [s]'), ('wall_time', 'wall time [s]'),
                       ('crashed', 'crashed'), ('final_position_error', 'final position error [m]'),
                       ('position_rmse', 'position RMSE [m]'),
                       ('modes_entered', 'supervisor modes entered')):
        if key in summary:
            lines.append(f'  {label}: {summary[key]}')
    realtime = summary.get('realtime')
    if realtime and 'latency_ms' in realtime:
        latency = realtime['latency_ms']
        lines.append(f"  real time: odom -> motors/command median {latency['median']} ms, "
                     f"p99 {latency['p99']} ms, max {latency['max']} ms (period "
                     f"{realtime['period_ms']} ms); {realtime['answered_within_period']:.2%} of "
                     f"the steps answered within the period; {realtime['stale_commands']} stale "
                     f"commands")
    if realtime and 'scheduling' in realtime:
        policies = sorted(set(realtime['scheduling'].values()))
        lines.append('  scheduling: ' + '; '.join(
            f"{policy}: {', '.join(n for n, p in realtime['scheduling'].items() if p == policy)}"
            for policy in policies))
    for criterion in summary['criteria']:
        mark = 'ok  ' if criterion['passed'] else 'FAIL'
        lines.append(f"  [{mark}] {criterion['name']}: {criterion['detail']}")
    for warning in summary.get('warnings', []):
        lines.append(f'  warning: {warning}')
    for problem in summary['problems']:
        lines.append(f'  problem: {problem}')
    return lines


def run_scenario(args):
    from qt_bringup.bringup import Run, parse_overrides
    scenario = load_scenario(args.scenario)
    if args.seed is not None:
        scenario['seed'] = args.seed
    if args.preset is not None:
        preset_parameters(args.preset)  # refuses an unknown name
        scenario['preset'] = args.preset
    from qt_bringup.run_parameters import check_parameters, run_parameters
    overrides = parse_overrides(args.set or [])
    if args.out and os.path.exists(os.path.join(args.out, 'bag')):
        raise ScenarioError(f'{os.path.abspath(args.out)} already holds a run; '
                            f'choose another --out')
    realtime = args.realtime or args.strict_realtime
    if args.priority is not None and not (realtime and 0 <= args.priority <= MAX_PRIORITY):
        raise ScenarioError(f'--priority {args.priority}: the SCHED_FIFO priority of a real-time '
                            f'run\'s flight nodes, 1-{MAX_PRIORITY}, or 0 for normal scheduling; '
                            f'with --realtime or --strict-realtime only')
    if args.live is not None and port_problem(args.live, args.live_host):
        raise ScenarioError(port_problem(args.live, args.live_host))
    check_parameters(run_parameters(scenario, overrides, realtime))
    out = os.path.abspath(args.out or default_out_dir(scenario['name']))
    priority = FLIGHT_PRIORITY if args.priority is None else args.priority
    live = None if args.live is None else (args.live_host, args.live)
    if live:
        print(f'live view: ws://{args.live_host}:{args.live} (Foxglove: Open connection, '
              f'Foxglove WebSocket)', file=sys.stderr)
    summary = Run(scenario, out, realtime=realtime, overrides=overrides,
                  strict_realtime=args.strict_realtime, priority=priority,
                  live=live).execute()
    print('\n'.join(report_lines(summary)), file=sys.stderr)
    print(out)
    if summary['outcome'] == 'interrupted':
        return 130
    return 0 if summary['outcome'] == 'passed' else 1


def add_live_options(parser):
    """--live [PORT] and --live-host: a Foxglove live view of what is recorded or played."""
    parser.add_argument('--live', nargs='?', type=int, const=DEFAULT_PORT, metavar='PORT',
                        help=f'serve the topics on a Foxglove WebSocket as they come (port '
                             f'default {DEFAULT_PORT}; open it in the Foxglove app)')
    parser.add_argument('--live-host', default=LOCALHOST, metavar='HOST',
                        help=f'address the live view binds to (default {LOCALHOST}: this '
                             f'machine only)')


def add_live_commands(sub):
    """``node list``, ``topic list|echo|hz``, ``param list|get|set`` (qt_bringup.live)."""
    from qt_bringup import live

    def command(group, name, function, help_text):
        parser = group.add_parser(name, help=help_text)
        parser.add_argument('--domain', type=int, help='ROS domain of the graph (default: '
                                                       'ROS_DOMAIN_ID, else the only run going)')
        parser.set_defaults(live=function)
        return parser
    nodes = sub.add_parser('node', help='nodes of a running graph').add_subparsers(
        dest='node_command', required=True)
    command(nodes, 'list', live.node_list, 'the nodes')
    topics = sub.add_parser('topic', help='topics of a running graph').add_subparsers(
        dest='topic_command', required=True)
    command(topics, 'list', live.topic_list, 'the topics').add_argument(
        '-t', '--show-types', action='store_true', help='with their types')
    echo = command(topics, 'echo', live.topic_echo, "print a topic's messages as YAML")
    echo.add_argument('topic')
    echo.add_argument('--once', action='store_true', help='one message, then exit')
    echo.add_argument('--field', help='only this field (dotted, e.g. pose.pose.position)')
    echo.add_argument('--no-arr', action='store_true', help='arrays as their length')
    echo.add_argument('--timeout', type=float, help='exit 2 if nothing came within this [s]')
    hz = command(topics, 'hz', live.topic_hz, "a topic's rate, every second")
    hz.add_argument('topic')
    hz.add_argument('--duration', type=float, help='exit after this many seconds')
    params = sub.add_parser('param', help='parameters of a running node').add_subparsers(
        dest='param_command', required=True)
    command(params, 'list', live.param_list, "a node's parameters").add_argument('node')
    get = command(params, 'get', live.param_get, "a parameter's value")
    get.add_argument('node')
    get.add_argument('name')
    set_ = command(params, 'set', live.param_set, 'set a parameter (the value read as YAML)')
    for name in ('node', 'name', 'value'):
        set_.add_argument(name)


def run_demo(args):
    """``qt demo``: fly the headline scenario, then write its report beside the bag."""
    status = run_scenario(args)
    if status == 130 or not os.path.isdir(os.path.join(args.out, 'bag')):
        return status
    from qt_bringup.report import write_report
    print('writing the report ...', file=sys.stderr)
    try:
        markdown, page = write_report([args.out], os.path.join(args.out, 'report'))
    except (OSError, ValueError, KeyError) as error:  # the flight's verdict stands
        print(f'qt demo: the report could not be written: {error!r}', file=sys.stderr)
        return status or 1
    print(f'report: {page} (one page, open it in a browser)\n        {markdown}',
          file=sys.stderr)
    return status


def run_replay(args):
    """``qt replay RUN --node NODE``: 0 when the node publishes what was recorded, else 1."""
    from qt_bringup.bringup import parse_overrides
    from qt_bringup.replay import STALL, ReplayError, differences, replay, run_node_parameters
    from qt_bringup.report import resolve_run
    from qt_bringup.run_parameters import check_parameters
    run_dir, _ = resolve_run(args.run)
    overrides = parse_overrides(args.set or [])
    if set(overrides) - {args.node}:
        raise ScenarioError(f'--set names {", ".join(sorted(set(overrides) - {args.node}))}: '
                            f'a replay runs only --node {args.node}')
    overrides = overrides.get(args.node, {})
    check_parameters({args.node: run_node_parameters(run_dir, args.node, overrides)})
    try:
        result = replay(run_dir, args.node, overrides, args.timeout)
    except ReplayError as error:
        print(f'qt replay: {error}', file=sys.stderr)
        return 1
    lines = differences(result)
    counts = ', '.join(f'{len(data)} on {topic}' for topic, data in result.recorded.items())
    inputs = ', '.join(result.inputs) or 'none'
    if result.stalls:
        inputs += f'; {result.stalls} sent after waiting {STALL:g} s for a due output'
    if not lines:
        print(f'qt replay: {args.node} published what was recorded, byte for byte ({counts}; '
              f'inputs {inputs})')
        return 0
    print(f'qt replay: {args.node} departs from the recording (inputs {inputs}):')
    print('\n'.join(lines))
    return 1


def run_sweep(args):
    """``qt sweep SPEC``: every run of the spec not yet flown, then the results table."""
    from qt_bringup.sweep import Sweep, run_sweep as fly_sweep
    sweep = Sweep(args.spec, ROOT)
    if args.workers is not None and args.workers < 1:
        raise ScenarioError(f'--workers {args.workers}: give at least 1')
    if (args.engine == 'dask') != bool(args.scheduler):
        raise ScenarioError('--engine dask needs --scheduler ADDRESS (e.g. tcp://host:8786), '
                            'and --scheduler needs --engine dask')
    if args.engine == 'dask' and args.workers is not None:
        raise ScenarioError('--workers is for the local engine; a Dask cluster runs a run per '
                            'worker thread')
    sweep.check()
    out = os.path.abspath(args.out or os.path.join(ROOT, 'bags', 'sweeps', sweep.name))
    status = fly_sweep(sweep, out, ROOT, args.workers,
                       log=lambda line: print(line, file=sys.stderr, flush=True),
                       scheduler=args.scheduler)
    print(os.path.join(out, 'results.csv'))
    return status


def run_bag(args):
    """``qt bag recover BAG``: rebuild a bag whose recorder did not close it."""
    from qt_bringup.bag_recover import recover
    directory = args.bag
    if os.path.isdir(os.path.join(directory, 'bag')):
        directory = os.path.join(directory, 'bag')  # a run directory
    if not os.path.isdir(directory):
        raise ValueError(f'{args.bag}: no such bag or run directory')
    try:
        count = recover(directory)
    except OSError as error:
        print(f'qt bag recover: {error}', file=sys.stderr)
        return 1
    print(f'recovered {count} messages into {directory}')
    return 0


def run_report(args):
    from qt_bringup.report import resolve_run, write_report
    from qt_bringup.sweep_report import is_sweep_dir, write_sweep_report
    if len(args.bags) == 1 and is_sweep_dir(args.bags[0]):
        sweep_dir = os.path.abspath(args.bags[0])
        print(write_sweep_report(sweep_dir, os.path.abspath(
            args.out or os.path.join(sweep_dir, 'report'))))
        return 0
    run_dir, _ = resolve_run(args.bags[0])
    out = os.path.abspath(args.out or os.path.join(os.path.dirname(run_dir), 'report'))
    print('\n'.join(write_report(args.bags, out, after=args.after)))
    return 0


def suite_workers():
    """pytest-xdist workers of the suite's first phase: one per core, at most MAX_TEST_WORKERS."""
    return min(len(os.sched_getaffinity(0)), MAX_TEST_WORKERS)


def run_tests(pytest_args):
    """pytest on tests/, or on what the arguments name (then as one pytest run).

    Without arguments, in two phases: every test but those marked ``alone``, a test file per
    worker on :func:`suite_workers` workers (lockstep flights do not depend on timing, so they
    share the cores), then the ``alone`` tests (real-time flights) with nothing else running.
    Quiet, naming the ten slowest items of each phase. The exit status is the first failure's.
    """
    pytest = [sys.executable, '-m', 'pytest']
    if pytest_args:
        paths = [a for a in pytest_args if not a.startswith('-')]
        return subprocess.call(pytest + ([] if paths else [os.path.join(ROOT, 'tests')]) +
                               pytest_args, cwd=ROOT)
    suite = pytest + [os.path.join(ROOT, 'tests'), '-q', '--durations=10']
    workers = suite_workers()
    parallel = ['-n', str(workers), '--dist', 'loadfile'] if workers > 1 else []
    statuses = [subprocess.call(suite + parallel + ['-m', 'not alone'], cwd=ROOT),
                subprocess.call(suite + ['-m', 'alone'], cwd=ROOT)]
    return next((status for status in statuses if status != 0), 0)


def main(argv=None):
    # Ctrl-C (SIGINT) stops every command, also one started with SIGINT ignored, as a
    # background job of a script is (`./qt sweep ... &`); what it starts inherits the default.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    parser = argparse.ArgumentParser(prog='qt', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest='command', required=True)
    demo = sub.add_parser('demo', help='fly the headline scenario (pursuit_demo) and write '
                                       'its report')
    demo.add_argument('--out', help='run directory (default bags/<scenario>-<time>)')
    sub.add_parser('test', help='run the test suite (pytest; further arguments go to pytest)')
    run = sub.add_parser('run', help='run a scenario')
    run.add_argument('scenario', help='a name from `qt scenarios` or a path to a scenario file')
    run.add_argument('--seed', type=int, help="override the scenario's seed")
    run.add_argument('--preset', help="parameter preset (the scenario's preset field): tuned "
                                      '(the defaults) or thesis (the tables as printed)')
    run.add_argument('--out', help='run directory (default bags/<scenario>-<time>)')
    run.add_argument('--realtime', action='store_true',
                     help='step on the wall clock instead of lockstep')
    run.add_argument('--strict-realtime', action='store_true',
                     help='real time, and a chain latency p99 over the period fails the run')
    run.add_argument('--priority', type=int, metavar='P',
                     help=f'real time: SCHED_FIFO priority of the flight nodes (default '
                          f'{FLIGHT_PRIORITY}; 0: normal scheduling)')
    run.add_argument('--set', action='append', metavar='NODE.PARAM=VALUE',
                     help='override a node parameter (repeatable)')
    add_live_options(run)
    sub.add_parser('scenarios', help='list the scenario library')
    sweep = sub.add_parser('sweep', help='fly a scenario over a grid of values (resumable)')
    sweep.add_argument('spec', help='a sweep spec file, or a name in the sweep library')
    sweep.add_argument('--out', help='sweep directory (default bags/sweeps/<spec name>; the '
                                     'same directory resumes)')
    sweep.add_argument('--workers', type=int, help="runs at once (default: the spec's, else "
                                                   'one per CPU)')
    sweep.add_argument('--engine', choices=('local', 'dask'), default='local',
                       help='local: a pool on this machine (default); dask: the workers of a '
                            'Dask cluster')
    sweep.add_argument('--scheduler', help='the Dask scheduler address, e.g. tcp://host:8786')
    sub.add_parser('dask', help="Dask's command line (scheduler, worker) in this environment")
    bench = sub.add_parser('bench', help='run benchmarks, print JSON')
    bench.add_argument('name', nargs='?', help='one benchmark (default: all)')
    report = sub.add_parser('report', help='markdown report with indices and plots of runs')
    report.add_argument('bags', nargs='+', metavar='BAG',
                        help='a run directory or its bag/ directory (several: overlaid), or '
                             'one sweep directory')
    report.add_argument('--out', help='report directory (default: report/ next to the first run)')
    report.add_argument('--after', type=float, default=0.0,
                        help='indices count samples from this time on [s] (default 0)')
    bag = sub.add_parser('bag', help='bag tools')
    bag_commands = bag.add_subparsers(dest='bag_command', required=True)
    recover = bag_commands.add_parser(
        'recover', help='rebuild the index and metadata.yaml of a bag whose recorder died '
                        '(every message up to the last complete chunk)')
    recover.add_argument('bag', help='a bag directory or a run directory')
    info = bag_commands.add_parser('info', help="a bag's files, duration and topics with "
                                                'their types and counts (as ros2 bag info)')
    info.add_argument('bag', help='a bag directory or a run directory')
    play = bag_commands.add_parser('play', help="publish a bag's messages again, with their "
                                                'recorded QoS and pace (as ros2 bag play)')
    play.add_argument('bag', help='a bag directory or a run directory')
    play.add_argument('--rate', type=float, default=1.0, help='pace factor (default 1)')
    play.add_argument('--topics', nargs='+', metavar='TOPIC', help='only these topics')
    play.add_argument('--clock', action='store_true',
                      help='also publish /clock, the run\'s simulated time (use_sim_time)')
    play.add_argument('--domain', type=int, help='ROS domain to play on (default: '
                                                 'ROS_DOMAIN_ID, the only run going, or 0)')
    add_live_options(play)
    add_live_commands(sub)
    replay = sub.add_parser('replay', help="play a run's inputs of one node into a new "
                                           'process of it; compare its output with the bag')
    replay.add_argument('run', help='a run directory (bag/ and params/) or its bag/')
    replay.add_argument('--node', required=True, help='the node to replay, e.g. controller')
    replay.add_argument('--set', action='append', metavar='NODE.PARAM=VALUE',
                        help="override a parameter of the node (repeatable)")
    replay.add_argument('--timeout', type=float, default=10.0,
                        help='wall time [s] to wait for an answer (default 10)')
    fixtures = sub.add_parser('fixtures', help='list the replay fixtures, or regenerate them')
    fixtures.add_argument('action', nargs='?', choices=('list', 'regenerate'), default='list')
    fixtures.add_argument('names', nargs='*', metavar='NAME', help='fixtures (default: all)')
    keys = sub.add_parser('teleop', help='DrEAM operator at the keyboard: the virtual drone on '
                                         'operator/pose, the phantom shown (a --realtime run '
                                         'with the teleop node)')
    keys.add_argument('--domain', type=int, help='ROS domain of the graph (default: '
                                                 'ROS_DOMAIN_ID, or the only run going)')
    keys.add_argument('--rate', type=float, default=100.0, help='poses per second (100)')
    keys.add_argument('--step', type=float, default=0.1, help='metres per key press (0.1)')
    keys.add_argument('--turn', type=float, default=10.0, help='degrees per key press (10)')
    keys.add_argument('--start', type=float, nargs=3, default=(0.0, 0.0, 1.0),
                      metavar=('X', 'Y', 'Z'), help='where the virtual drone starts, real frame')
    keys.add_argument('--heading', type=float, default=0.0, help='its heading [deg] (0)')
    keys.add_argument('--scene', type=float, nargs=6, metavar='B',
                      help="the scene box (4.40) as the teleop node's scene parameter "
                           '(virtual frame; default: its default)')
    sub.add_parser('help', help='this help')
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ['test']:
        return run_tests(argv[1:])
    if argv[:1] == ['dask']:  # a sweep cluster's scheduler and workers, with the workspace set up
        os.execv(sys.executable, [sys.executable, '-m', 'dask'] + argv[1:])
    args = parser.parse_args(argv)

    try:
        if args.command == 'help':
            parser.print_help()
            return 0
        if args.command == 'scenarios':
            for name, scenario in library().items():
                print(f'{name:24s} {scenario["description"]}')
                for kind, spec in scenario['success'].items():
                    print(f'{"":26s}- {describe(kind, spec)}')
            return 0
        if args.command == 'demo':
            return run_demo(run.parse_args([DEMO_SCENARIO, '--out', os.path.abspath(
                args.out or default_out_dir(DEMO_SCENARIO))]))
        if args.command == 'run':
            return run_scenario(args)
        if args.command == 'sweep':
            return run_sweep(args)
        if args.command == 'bench':
            from qt_bringup.benchmarks import run_benchmarks
            return run_benchmarks(args.name)
        if args.command == 'report':
            return run_report(args)
        if args.command == 'bag' and args.bag_command == 'info':
            from qt_bringup.live import bag_info
            return bag_info(args)
        if args.command == 'bag' and args.bag_command == 'play':
            from qt_bringup.bag_play import bag_play
            return bag_play(args)
        if args.command == 'bag':
            return run_bag(args)
        if args.command in ('node', 'topic', 'param'):
            try:
                return args.live(args)
            except BrokenPipeError:  # `| head`: the reader has what it wanted
                os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
                return 0
        if args.command == 'teleop':
            from qt_bringup.teleop_keys import teleop
            if not (args.rate > 0 and args.step > 0 and args.turn > 0):
                raise ScenarioError('--rate, --step and --turn must be > 0')
            return teleop(args)
        if args.command == 'replay':
            return run_replay(args)
        if args.command == 'fixtures':
            from qt_bringup.fixtures import load_fixtures, regenerate
            if args.action == 'regenerate':
                return regenerate(ROOT, args.names)
            specs = load_fixtures(ROOT)
            if set(args.names) - set(specs):
                raise ScenarioError(f'no fixture {", ".join(sorted(set(args.names) - set(specs)))}'
                                    f'; fixtures: {", ".join(specs)}')
            for name in args.names or specs:
                spec = specs[name]
                print(f'{name:22s} {spec["scenario"]} {" ".join(spec["set"])}; replays '
                      f'{", ".join(spec["replay"])}')
            return 0
    except (ScenarioError, ValueError, DomainError, LiveError) as error:
        print(f'qt {args.command}: {error}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # before a run's own handlers are in place (its checks)
        print(f'qt {args.command}: interrupted', file=sys.stderr)
        return 130
    return 0


if __name__ == '__main__':
    sys.exit(main())
