#!/usr/bin/env python3
"""A small client of onral-session (docs/session.md), standard library only.

As a library: OnralSession starts the tool and sends one request a line.

    with OnralSession(["onral-session", "--state", "st", "--dataset-dir", "out/mylab"]) as s:
        step = s.query("obj_003", ["red"])
        while "action" in step:
            trial_dir = my_robot.perform(step["action"])       # records data/recording_layout.md
            step = s.observed(trial_dir)                        # or s.failed()
        s.label({"red": True})

As a script: the live loop with the synthetic robot (onral-synth trial) standing in for yours,
resumable: each step is chosen from the session's status, so a killed session (or client)
restarted on the same --state goes on where it stopped.

    onral_client.py --bin build/bin --state st --dataset-dir out/mylab --robot-dir live \\
        --labels out/synth40/labels.csv --objects 40 --seed 5 --queries 20
"""

import argparse
import csv
import json
import os
import random
import subprocess
import sys


class SessionError(RuntimeError):
    """The session replied {"error": ...} to a request."""


class OnralSession:
    """One onral-session process, driven through its stdin and stdout."""

    def __init__(self, command):
        self.process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                        text=True, bufsize=1)

    def request(self, message):
        """Sends one request (a dict); returns the reply (a dict). Raises SessionError on
        {"error": ...} and RuntimeError when the session ended."""
        self.process.stdin.write(json.dumps(message) + "\n")
        self.process.stdin.flush()
        line = self.process.stdout.readline()
        if not line:
            raise RuntimeError("onral-session ended (status %s)" % self.process.wait())
        reply = json.loads(line)
        if "error" in reply:
            raise SessionError(reply["error"])
        return reply

    def send_only(self, message):
        """Sends a request without reading its reply (for tests that kill the session)."""
        self.process.stdin.write(json.dumps(message) + "\n")
        self.process.stdin.flush()

    def query(self, obj, attributes):
        return self.request({"cmd": "query", "object": obj, "attributes": list(attributes)})

    def observed(self, trial_dir):
        return self.request({"cmd": "observed", "trial_dir": str(trial_dir)})

    def failed(self):
        return self.request({"cmd": "failed"})

    def label(self, values):
        return self.request({"cmd": "label", "values": dict(values)})

    def cancel(self):
        """Drops the pending query: nothing it sensed is learned (an evaluation, an aborted try)."""
        return self.request({"cmd": "cancel"})

    def retrain(self):
        return self.request({"cmd": "retrain"})

    def status(self):
        return self.request({"cmd": "status"})

    def kill(self):
        """SIGKILL, as a crash would."""
        self.process.kill()
        self.process.wait()

    def close(self):
        """Ends the session (end of input) and returns its exit status."""
        if self.process.poll() is None:
            self.process.stdin.close()
            return self.process.wait()
        return self.process.returncode

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def read_labels(path):
    """labels.csv (object,attribute,value) -> {object: {attribute: bool}}."""
    truth = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            truth.setdefault(row["object"], {})[row["attribute"]] = row["value"] == "1"
    return truth


class SynthRobot:
    """The synthetic robot: records a trial on demand with onral-synth trial."""

    def __init__(self, bin_dir, out_dir, objects, seed):
        self.bin_dir, self.out_dir, self.objects, self.seed = bin_dir, out_dir, objects, seed

    def perform(self, obj, behavior, trial):
        out = subprocess.run([os.path.join(self.bin_dir, "onral-synth"), "trial", "--out", self.out_dir,
                              "--object", obj, "--behavior", behavior, "--trial", str(trial),
                              "--objects", str(self.objects), "--seed", str(self.seed)],
                             check=True, capture_output=True, text=True)
        return out.stdout.strip()


def plan_query(index, objects, attributes, seed, per_query=1):
    """The index-th query of a run: an object and attributes drawn from (seed, index) alone,
    so a restarted client asks the same."""
    rng = random.Random(seed * 1000003 + index)
    return rng.choice(objects), sorted(rng.sample(attributes, per_query))


def step(session, robot, truth, objects, attributes, seed, num_queries):
    """Sends the next request the session's status calls for; returns the reply, or None when
    num_queries queries are labeled. Trial numbers come from (query, step): resumable."""
    status = session.status()
    pending = status["pending"]
    if pending is None:
        if status["labeled"] >= num_queries:
            return None
        obj, attrs = plan_query(status["labeled"], objects, attributes, seed)
        return session.query(obj, attrs)
    if pending["waiting_for"] == "observed":
        trial = 1000 + 60 * status["labeled"] + len(pending["steps"])
        trial_dir = robot.perform(pending["object"], pending["action"], trial)
        return session.observed(trial_dir)
    values = {a: truth[pending["object"]][a] for a in pending["attributes"]}
    return session.label(values)


def answers_right(session, robot, truth, test_queries):
    """Whether the session's current models answer each test query right, one bool per query:
    each (object, attributes) asked and answered, then cancelled, so nothing is learned. Step k
    of test query i records trial 5000 + 40 * i + k (k < 40), so every evaluation of the same
    queries sees the same recordings where it takes the same actions: two generations compared
    query by query."""
    right = []
    for index, (obj, attrs) in enumerate(test_queries):
        reply = session.query(obj, attrs)
        steps = 0
        while "action" in reply:
            reply = session.observed(robot.perform(obj, reply["action"], 5000 + 40 * index + steps))
            steps += 1
        right.append(all(reply["answer"][a] == truth[obj][a] for a in attrs))
        session.cancel()
    return right


def evaluate(session, robot, truth, test_queries):
    """Test accuracy of the session's current models (answers_right(), as a fraction)."""
    right = answers_right(session, robot, truth, test_queries)
    return sum(right) / len(right)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bin", required=True, help="folder of onral-session and onral-synth")
    parser.add_argument("--state", required=True)
    parser.add_argument("--dataset-dir", required=True)
    parser.add_argument("--robot-dir", required=True, help="where the synthetic robot records")
    parser.add_argument("--labels", required=True, help="labels.csv with the true values of the objects")
    parser.add_argument("--objects", type=int, default=30, help="onral-synth --objects of the robot's objects")
    parser.add_argument("--seed", type=int, default=1, help="onral-synth --seed (also draws the queries)")
    parser.add_argument("--queries", type=int, default=10)
    parser.add_argument("--attributes", help="comma-separated attributes to ask about (default: all learned)")
    parser.add_argument("--session-arg", action="append", default=[], help="extra onral-session argument")
    args = parser.parse_args(argv)
    truth = read_labels(args.labels)
    objects = sorted(truth)
    command = [os.path.join(args.bin, "onral-session"), "--state", args.state,
               "--dataset-dir", args.dataset_dir] + args.session_arg
    robot = SynthRobot(args.bin, args.robot_dir, args.objects, args.seed)
    with OnralSession(command) as session:
        attributes = args.attributes.split(",") if args.attributes else session.status()["attributes"]
        while True:
            reply = step(session, robot, truth, objects, attributes, args.seed, args.queries)
            if reply is None:
                break
            print(json.dumps(reply, sort_keys=True))
        status = session.status()
        print("labeled %d, correct %d, instances added %d, generation %d" %
              (status["labeled"], status["correct"], status["instances_added"], status["generation"]),
              file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
