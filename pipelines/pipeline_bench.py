#!/usr/bin/env python3
"""Times the experiment pipeline's stages on a few representative runs: import and learn of each
dataset present, then one onral-experiment run per run type (seed 1, one thread, as `make
experiments` runs them), in CPU seconds (user + sys of the child: the machine's other load
changes it less than wall time) and wall seconds, with each run's learn, solve and trial wall
seconds summed from run.json.

With --baseline BIN (the binaries of another build, e.g. of the previous commit) every step
also runs with it, alternating with the current build so both see the same load; the ratio is
current / baseline CPU, and the outputs of both must be byte-identical below the provenance
line (curve.csv, trials.jsonl, calibration.csv, attribute_accuracy.csv, observation_check.csv;
learn's cv/, observation_model.csv, attributes.txt, models/).
The table is also written to OUT/pipeline_bench.csv; the previous file's CPU seconds are shown
beside the new ones, so that a regression between two bench runs shows.
"""
import argparse
import csv
import filecmp
import json
import os
import resource
import subprocess
import sys
import time

RUNS = [  # (config, strategy): the run types the reproduction spends its time on
    ("cy101_n2", "itrs"),
    ("cy101_n2", "random-legal"),
    ("cy101_n1", "itrs"),
    ("ispy32_n2", "itrs"),
    ("ispy32_n1", "repeated-assembly"),
]
RUN_FILES = ["curve.csv", "trials.jsonl", "calibration.csv", "attribute_accuracy.csv", "observation_check.csv"]


def timed(command, log):
    """Runs command (stderr to log); returns (wall, cpu) seconds. Exits on failure."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.monotonic()
    with open(log, "w") as err:
        status = subprocess.call(command, stdout=subprocess.DEVNULL, stderr=err)
    wall = time.monotonic() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if status != 0:
        sys.exit(f"pipeline_bench: {' '.join(command)} failed ({status}), see {log}")
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def below_provenance(path):
    with open(path, "rb") as f:
        lines = f.read().split(b"\n")
    provenance = bool(lines) and (lines[0].startswith(b"#") or path.endswith(".jsonl"))
    return lines[1:] if provenance else lines


def same_tree(a, b):
    comparison = filecmp.dircmp(a, b)
    if comparison.left_only or comparison.right_only or comparison.diff_files or comparison.funny_files:
        return False
    _, mismatch, errors = filecmp.cmpfiles(a, b, comparison.common_files, shallow=False)
    return not mismatch and not errors and all(same_tree(os.path.join(a, d), os.path.join(b, d))
                                               for d in comparison.common_dirs)


def stage_seconds(run_dir):
    with open(os.path.join(run_dir, "run.json")) as f:
        batches = json.load(f)["batches"]
    return [sum(b[k] for b in batches) for k in ("learn_seconds", "solve_seconds", "trial_seconds")]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--bin", required=True, help="folder of the onral binaries to time")
    parser.add_argument("--baseline", help="folder of another build's binaries, timed in the same run")
    parser.add_argument("--data-dir", required=True, help="folder holding cy101/ and ispy32/ as published")
    parser.add_argument("--configs", required=True, help="pipelines/configs")
    parser.add_argument("--out", required=True, help="scratch folder (rewritten)")
    args = parser.parse_args()
    learn_args = {}
    with open(os.path.join(args.configs, "learn.mk")) as f:
        for line in f:
            if line.startswith("LEARN_ARGS_"):
                name, value = line.split(":=")
                learn_args[name[len("LEARN_ARGS_"):].strip()] = value.split()
    datasets = [d for d in ("cy101", "ispy32") if os.path.isdir(os.path.join(args.data_dir, d))]
    if not datasets:
        print(f"pipeline_bench: no cy101/ or ispy32/ in {args.data_dir}: skipped")
        return 0
    builds = [("current", args.bin)] + ([("baseline", args.baseline)] if args.baseline else [])
    previous = {}
    table_path = os.path.join(args.out, "pipeline_bench.csv")
    if os.path.exists(table_path):
        with open(table_path) as f:
            previous = {(r["step"], r["build"]): r for r in csv.DictReader(f)}
    rows, identical = [], True

    def record(step, build, wall, cpu, stages=(None, None, None)):
        rows.append({"step": step, "build": build, "wall": f"{wall:.2f}", "cpu": f"{cpu:.2f}",
                     "learn": "" if stages[0] is None else f"{stages[0]:.2f}",
                     "solve": "" if stages[1] is None else f"{stages[1]:.2f}",
                     "trials": "" if stages[2] is None else f"{stages[2]:.2f}"})

    for dataset in datasets:
        for name, bin_dir in builds:
            folder = os.path.join(args.out, name, dataset)
            subprocess.call(["rm", "-rf", folder])
            os.makedirs(os.path.dirname(folder), exist_ok=True)
            wall, cpu = timed([os.path.join(bin_dir, "onral-import"), dataset, "--source",
                               os.path.join(args.data_dir, dataset), "--out", folder], folder + ".import.log")
            record(f"import {dataset}", name, wall, cpu)
            wall, cpu = timed([os.path.join(bin_dir, "onral-learn"), "run", "--dataset-dir", folder] +
                              learn_args.get(dataset, []), folder + ".learn.log")
            record(f"learn {dataset}", name, wall, cpu)
        if args.baseline:
            a, b = (os.path.join(args.out, n, dataset) for n, _ in builds)
            same = all(filecmp.cmp(os.path.join(a, f), os.path.join(b, f), shallow=False)
                       for f in ("observation_model.csv", "attributes.txt")) and \
                same_tree(os.path.join(a, "cv"), os.path.join(b, "cv")) and \
                same_tree(os.path.join(a, "models"), os.path.join(b, "models"))
            identical = identical and same
            print(f"learn {dataset}: outputs {'identical' if same else 'DIFFER'}")
    for config, strategy in RUNS:
        dataset = config.split("_")[0]
        if dataset not in datasets:
            continue
        step = f"{config} {strategy}"
        for name, bin_dir in builds:
            run_dir = os.path.join(args.out, name, "runs", f"{config}_{strategy}")
            os.makedirs(run_dir, exist_ok=True)
            wall, cpu = timed([os.path.join(bin_dir, "onral-experiment"), "--config",
                               os.path.join(args.configs, config + ".json"), "--dataset-dir",
                               os.path.join(args.out, "current", dataset), "--set", f"strategy={strategy}",
                               "--seed", "1", "--threads", "1", "--out", run_dir], run_dir + ".log")
            record(step, name, wall, cpu, stage_seconds(run_dir))
        if args.baseline:
            a, b = (os.path.join(args.out, n, "runs", f"{config}_{strategy}") for n, _ in builds)
            same = all(below_provenance(os.path.join(a, f)) == below_provenance(os.path.join(b, f))
                       for f in RUN_FILES)
            identical = identical and same
            print(f"{step}: outputs {'identical' if same else 'DIFFER'}")
    cpu_of = {(r["step"], r["build"]): float(r["cpu"]) for r in rows}
    print(f"{'step':<32} {'build':<9} {'wall s':>7} {'cpu s':>7} {'learn':>6} {'solve':>6} {'trials':>6}"
          f" {'cpu/base':>8} {'cpu prev':>8}")
    for r in rows:
        base = cpu_of.get((r["step"], "baseline"))
        ratio = f"{float(r['cpu']) / base:.2f}" if base and r["build"] == "current" else ""
        prev = previous.get((r["step"], r["build"]), {}).get("cpu", "")
        print(f"{r['step']:<32} {r['build']:<9} {r['wall']:>7} {r['cpu']:>7} {r['learn']:>6} {r['solve']:>6}"
              f" {r['trials']:>6} {ratio:>8} {prev:>8}")
    print("(cpu: user + sys of the child; learn, solve, trials: the run's wall seconds per stage from run.json)")
    with open(table_path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        writer.writeheader()
        writer.writerows(rows)
    if not identical:
        print("pipeline_bench: the current build's outputs differ from the baseline's")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
