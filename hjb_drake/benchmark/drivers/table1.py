"""Regenerates the paper's Table I under its protocol (section V-D).

    python examples/run_table_benchmark.py            # the full protocol
    python examples/run_table_benchmark.py --smoke    # a tiny version (< 2 min)
    python examples/run_table_benchmark.py --resume   # go on with a stopped run
    python examples/run_table_benchmark.py --cluster tcp://host:8786   # on Dask

Steps: generate (or load) the seeded task sets; calibrate every method's gain
so all reach the same median convergence time on a calibration set; run every
(method, case, task, trial) episode in parallel, trial by trial; write
docs/results/table1.md, table1.csv, episodes.csv.gz and table1.png (or the
--output-dir), with the paper's values beside ours.

Every finished episode is appended to episodes.partial.jsonl in the output
directory. ``--resume`` reuses the output directory's calibration.json,
episodes.csv.gz and that checkpoint, and runs only what is missing;
``--time-budget`` stops starting new trials after so many minutes and reports
the trials finished so far (the table says how many).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from dataclasses import asdict
from pathlib import Path

from hjb_drake.benchmark.calibration import (
    SMOKE_CALIBRATION,
    CalibrationProtocol,
    calibrate_methods,
    calibration_target,
    load_calibration,
)
from hjb_drake.benchmark.calibration import calibration_tasks as calibration_set
from hjb_drake.benchmark.cluster import Cluster, add_cluster_argument, run_with_cluster
from hjb_drake.benchmark.episodes import Protocol
from hjb_drake.benchmark.failures import branch_counts
from hjb_drake.benchmark.methods import (
    METHOD_NAMES,
    make_method,
    method_error,
    methods_line,
)
from hjb_drake.benchmark.options import (
    at_least_one,
    invocation,
    positive_number,
    seed_number,
)
from hjb_drake.benchmark.report import (
    EPISODES_FILE,
    both_ways_lines,
    bounds_note,
    load_summaries,
    write_report,
)
from hjb_drake.benchmark.runner import (
    comma_separated,
    finished_episodes,
    forget_methods,
    job_key,
    make_jobs,
    rerun_error,
    run_jobs,
)
from hjb_drake.benchmark.tasks import CASES, SamplingConfig, generate_task_set
from hjb_drake.geometry.arm_spheres import make_arm_spheres
from hjb_drake.loading import ScenarioError, check_positive
from hjb_drake.model.arm import make_kinematics_plant
from hjb_drake.model.kinematics import ArmKinematics
from hjb_drake.output_files import OUTPUTS
from hjb_drake.sim.configs import PLANT_MODES


def parse_args(argv):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--smoke", action="store_true", help="2 tasks per case, 2 trials"
    )
    parser.add_argument(
        "--methods",
        default=",".join(METHOD_NAMES),
        help="comma-separated: registered controllers (hjb-drake "
        "list-controllers) or module:attribute naming a ControllerSpec "
        f"(default: {','.join(METHOD_NAMES)})",
    )
    parser.add_argument(
        "--trials", type=at_least_one, help="trials per task (default 10; smoke 2)"
    )
    parser.add_argument(
        "--max-tasks", type=at_least_one, help="tasks per case (default all)"
    )
    parser.add_argument("--workers", type=at_least_one, default=os.cpu_count() or 1)
    parser.add_argument(
        "--calibration-tasks", type=at_least_one, help="default 8; smoke 2"
    )
    parser.add_argument(
        "--target-time",
        type=positive_number,
        help="median convergence time to calibrate to (default: the HJB law's at gain 1)",
    )
    parser.add_argument(
        "--output-dir",
        type=Path,
        help="default: outputs/table1 (smoke: outputs/table1_smoke); the "
        "committed pages: docs/results",
    )
    parser.add_argument("--seed", type=seed_number, default=SamplingConfig().seed)
    parser.add_argument(
        "--resume",
        action="store_true",
        help="reuse the output directory's calibration and finished episodes",
    )
    parser.add_argument(
        "--rerun",
        default="",
        help="with --resume, methods (comma-separated) whose episodes run "
        "again (after a change to them; the others are reused)",
    )
    parser.add_argument(
        "--time-budget",
        type=positive_number,
        help="minutes after which no new trial starts (the first always "
        "runs; default: no limit)",
    )
    parser.add_argument(
        "--command-stage",
        action="store_true",
        help="put the command stage (acceleration limit, braking) on every "
        "method's command alike (default: off, the paper's protocol)",
    )
    parser.add_argument(
        "--plant",
        choices=PLANT_MODES,
        default="kinematic",
        help="the plant every episode runs on (default: kinematic, the "
        "paper's protocol; dynamic: the servo-driven MultibodyPlant, about "
        "10x the cost, with the command stage on)",
    )
    parser.add_argument(
        "--following-error-limit",
        type=float,
        metavar="RAD",
        help="with the command stage, its protective stop on every method "
        "alike: the arm is brought to rest while a joint is farther than RAD "
        "from its commanded position (a contact; default: none)",
    )
    add_cluster_argument(parser)
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    return args


def calibration_protocol(args) -> CalibrationProtocol:
    """The calibration protocol the flags say (``calibration``'s own; the
    smoke run's with --smoke)."""
    base = SMOKE_CALIBRATION if args.smoke else CalibrationProtocol()
    return dataclasses.replace(
        base,
        num_tasks=args.calibration_tasks or base.num_tasks,
        target_time=args.target_time,
    )


def _print_calibration(method, result) -> None:
    print(
        f"  {method.name:13s} gain {result.gain:8.4g}  median {result.median_time:6.2f} s"
        f"  ({len(result.history)} evaluations)",
        flush=True,
    )


def resumed_calibration(path: Path, methods, tasks, protocol, calibration):
    """The calibration of `methods` from an earlier run's file; a method the
    file lacks (one added since) is calibrated to the file's target and
    added to it."""
    records = json.loads(path.read_text())
    stored = {record["method"] for record in records}
    known = [m.name for m in methods if m.name in stored]
    loaded = dict(zip(known, load_calibration(path, known)))
    missing = [m for m in methods if m.name not in loaded]
    if missing:
        target = records[0]["target_time"]
        print(f"calibrating {', '.join(m.name for m in missing)} to {target:.2f} s")
        for result in calibrate_methods(
            missing, tasks, protocol, calibration, target, _print_calibration
        ):
            loaded[result.method] = result
            records.append(asdict(result))
        path.write_text(json.dumps(records, indent=1))
    return [loaded[m.name] for m in methods]


def branch_note(kinematics, task_set) -> str:
    """What the sampler's regulation tasks ask of a method's IK branch."""
    counts = branch_counts(kinematics, task_set)
    return (
        f"IK branches (closed-form IK of each regulation target from its start): "
        f"{counts.off_start_branch} of {counts.tasks} targets have no solution on "
        "the start's own branch within the joint limits; for "
        f"{counts.nearest_on_other_branch} the nearest solution is on another "
        f"branch; {counts.unreachable} have none at all."
    )


def without_stage_lines(summaries, names, calibration, seed) -> list[str]:
    """The same episodes of the committed paper's-protocol run (no stage),
    side by side with `summaries`, for the methods whose gains there are
    the ones this run used (a stage run resumed from a copy of that
    run's calibration.json); none when there is no such run."""
    plain_dir = Path("docs/results")
    if seed != SamplingConfig().seed or not (plain_dir / EPISODES_FILE).exists():
        return []
    stored = {
        r["method"]: r["gain"]
        for r in json.loads((plain_dir / "calibration.json").read_text())
    }
    same = [r.method for r in calibration if stored.get(r.method) == r.gain]
    lines = both_ways_lines(
        summaries, load_summaries(plain_dir / EPISODES_FILE), same, CASES
    )
    if len(lines) <= 2:
        return []
    return [
        "## The same episodes without the stage",
        "",
        (
            f"From `{plain_dir / EPISODES_FILE}` (the paper's protocol, the "
            "same calibrated gains): the episodes of this run's tasks and "
            "trials, ANTC as the mean over trials."
        ),
        "",
        *lines,
    ]


def flag_error(args) -> str | None:
    """What is wrong with the flags (one line), or None: said before a
    cluster starts or anything is written."""
    limit = args.following_error_limit
    if limit is not None:
        # (The scenario field's own check, so both say the same.)
        try:
            check_positive(limit, "--following-error-limit")
        except ScenarioError as error:
            return str(error)
        if not (args.command_stage or args.plant == "dynamic"):
            return (
                "--following-error-limit: the protective stop is the command "
                "stage's (add --command-stage, or --plant dynamic)"
            )
    names = comma_separated(args.methods)
    error = method_error(names)
    if error:
        return error
    names = [make_method(name).name for name in names]
    return rerun_error(comma_separated(args.rerun), names, args.resume)


def main(argv=None) -> int:
    args = parse_args(argv)
    error = flag_error(args)
    if error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    # (Connected before calibrating: a bad --cluster fails in seconds.)
    return run_with_cluster(args, lambda cluster: run(args, cluster))


def run(args, cluster: Cluster | None) -> int:
    """Runs the protocol the flags say, its episodes on `cluster` (None:
    the local process pool); returns the exit code."""
    start = time.perf_counter()
    where = f"{args.workers} workers" if cluster is None else cluster.describe()
    smoke = args.smoke
    # (The dynamic plant has the stage on, as every run on it does by
    # default.)
    stage = args.command_stage or args.plant == "dynamic"
    suffix = (
        ("_stage" if args.command_stage else "")
        + ("_dynamic" if args.plant == "dynamic" else "")
        + ("_protective" if args.following_error_limit is not None else "")
    )
    output_dir = args.output_dir or (
        OUTPUTS / ("table1_smoke" + suffix) if smoke else OUTPUTS / ("table1" + suffix)
    )
    trials = args.trials or (2 if smoke else 10)
    max_tasks = args.max_tasks or (2 if smoke else None)
    protocol = Protocol(
        num_trials=trials,
        command_stage=stage,
        plant=args.plant,
        following_error_limit=args.following_error_limit,
    )
    methods = [make_method(name) for name in comma_separated(args.methods)]
    names = [method.name for method in methods]
    rerun = set(comma_separated(args.rerun))
    calibration_rules = calibration_protocol(args)

    kinematics = ArmKinematics(make_kinematics_plant())
    task_set = generate_task_set(
        kinematics, make_arm_spheres(), SamplingConfig(seed=args.seed)
    )
    task_set.save(output_dir / "tasks.json")
    calibration_tasks = calibration_set(task_set, calibration_rules.num_tasks)
    calibration_path = output_dir / "calibration.json"
    if args.resume and calibration_path.exists():
        print(f"resuming: gains from {calibration_path}")
        calibration = resumed_calibration(
            calibration_path, methods, calibration_tasks, protocol, calibration_rules
        )
        target = calibration[0].target_time
    else:
        target = calibration_target(calibration_rules, calibration_tasks, protocol)
        if calibration_rules.target_time is None:
            print(
                f"calibration target: the {calibration_rules.reference_method} "
                f"method's median convergence time, {target:.2f} s"
            )
        calibration = calibrate_methods(
            methods,
            calibration_tasks,
            protocol,
            calibration_rules,
            target,
            _print_calibration,
        )
        calibration_path.write_text(
            json.dumps([asdict(r) for r in calibration], indent=1)
        )
    calibrated = [
        method.with_gain(result.gain) for method, result in zip(methods, calibration)
    ]

    checkpoint = output_dir / "episodes.partial.jsonl"
    previous = []
    if args.resume and (output_dir / EPISODES_FILE).exists():
        previous = load_summaries(output_dir / EPISODES_FILE)
    elif not args.resume:
        checkpoint.unlink(missing_ok=True)
    if rerun:
        previous = [s for s in previous if s.method not in rerun]
        forget_methods(checkpoint, rerun)
    done = finished_episodes(checkpoint, previous)
    summaries = []
    ran = 0
    for trial in range(trials):
        jobs = [
            job
            for job in make_jobs(
                calibrated, task_set, protocol, CASES, max_tasks=max_tasks
            )
            if job.trial == trial
        ]
        pending = [
            job for job in jobs if job_key(calibrated, task_set, job) not in done
        ]
        minutes = (time.perf_counter() - start) / 60.0
        over_budget = args.time_budget is not None and minutes >= args.time_budget
        if pending and over_budget and (summaries or done):
            # Trials already finished (an earlier run's) are still reported.
            print(f"time budget reached after {trial} trials ({minutes:.1f} min)")
            break
        ran += len(pending)
        print(
            f"trial {trial + 1}/{trials}: {len(jobs)} episodes on {where}",
            flush=True,
        )
        summaries += run_jobs(
            calibrated,
            task_set,
            protocol,
            jobs,
            workers=args.workers,
            checkpoint=checkpoint,
            previous=previous,
            cluster=cluster,
        )
    trials_done = len({s.trial for s in summaries})
    elapsed = time.perf_counter() - start
    reused = len(summaries) - ran
    resumed = (
        f"; {reused} of them were run by earlier invocations (`--resume`), whose "
        "wall time is not in this figure"
        if reused
        else ""
    )
    command = invocation(args.argv)
    notes = [
        (
            f"Generated by `{command}`: {ran} episodes run in {elapsed / 60:.1f} min "
            f"on {where}, {len(summaries)} episodes reported{resumed}."
        ),
        (
            f"Protocol: {json.dumps(asdict(protocol))}; tasks: `tasks.json` (seed "
            f"{args.seed}); {trials_done} of {trials} trials per task; {args.plant} "
            f"plant at 125 Hz; calibration target {target:.2f} s (median "
            f"convergence time on {len(calibration_tasks)} regulation tasks)."
        ),
        (
            f"Calibration: {json.dumps(asdict(calibration_rules))} "
            "(hjb_drake.benchmark.calibration.calibrate_methods)."
        ),
        methods_line(methods),
        branch_note(kinematics, task_set),
        bounds_note(summaries, names, protocol.plant),
    ]
    appendix = []
    if args.command_stage:
        appendix = without_stage_lines(summaries, names, calibration, args.seed)
    paths = write_report(
        summaries,
        names,
        calibration,
        output_dir,
        title="Table I, reproduced"
        + (" with the command stage on every method" if stage else "")
        + (" on the dynamic plant" if args.plant == "dynamic" else "")
        + (
            " with the protective stop"
            if args.following_error_limit is not None
            else ""
        )
        + (" (smoke run)" if smoke else ""),
        notes=notes,
        appendix=appendix,
    )
    if trials_done == trials:
        checkpoint.unlink(missing_ok=True)
    for kind, path in paths.items():
        print(f"wrote {kind}: {path}")
    print(f"total {elapsed:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
