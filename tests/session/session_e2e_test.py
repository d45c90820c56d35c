#!/usr/bin/env python3
"""End to end: onral-session for 100 queries with the synthetic robot answering every action
(onral-synth trial), through the example client. Checks that the answers get better as labels
arrive, and that a session SIGKILLed in the middle of requests (retrainings included) and
restarted ends byte for byte where an uninterrupted one does: no instance lost or added twice.
Usage: session_e2e_test.py SOURCE_DIR BIN_DIR WORK_DIR"""

import json
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.join(sys.argv[1], "examples"))
import onral_client  # noqa: E402

src, bin_dir, work = sys.argv[1:4]
NUM_QUERIES = 100
BATCH = 10
SEED = 5
ATTRIBUTES = ["full", "heavy", "red"]
NUM_OBJECTS = 72


def fail(message):
    print("FAIL: " + message, file=sys.stderr)
    sys.exit(1)


def run(*args):
    subprocess.run([os.path.join(bin_dir, args[0])] + list(args[1:]), check=True, cwd=work,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
# What the robot knew before, as the loop's pretraining leaves it: each behavior performed once
# on each of 12 objects. Each attribute needs its own behavior, reached through others: red by
# look, heavy by lift (after grasp), full by shake (after grasp and lift).
run("onral-synth", "--out", "rec", "--objects", "12", "--trials", "1", "--seed", str(SEED),
    "--behaviors", "look,grasp,lift,shake", "--quiet")
run("onral-extract", "--recordings", "rec", "--out", "ds", "--behaviors", "look", "--modalities", "color")
run("onral-extract", "--recordings", "rec", "--out", "ds", "--behaviors", "grasp,lift,shake", "--modalities",
    "audio,haptics")
shutil.copy(os.path.join(src, "pipelines", "synth_costs.csv"), os.path.join(work, "ds", "costs.csv"))
with open(os.path.join(work, "attributes.txt"), "w") as f:
    f.write("\n".join(ATTRIBUTES) + "\n")
run("onral-learn", "run", "--dataset-dir", "ds", "--attributes", "attributes.txt", "--folds", "3")
# The truth of the objects the robot meets: the 12 known ones, 20 to learn on, 40 held out.
run("onral-synth", "--out", "truth", "--objects", str(NUM_OBJECTS), "--trials", "1", "--seed", str(SEED),
    "--behaviors", "look", "--quiet")
truth = onral_client.read_labels(os.path.join(work, "truth", "labels.csv"))
objects = sorted(o for o in truth if "obj_012" < o <= "obj_032")   # training objects
test_queries = [(o, [a]) for o in sorted(truth) if o > "obj_032" for a in ATTRIBUTES]  # 120 test queries
robot = onral_client.SynthRobot(bin_dir, os.path.join(work, "live"), NUM_OBJECTS, SEED)


def start(state):
    return onral_client.OnralSession([os.path.join(bin_dir, "onral-session"), "--state", os.path.join(work, state),
                                      "--dataset-dir", os.path.join(work, "ds"), "--config",
                                      os.path.join(src, "pipelines", "configs", "synth_n1.json"),
                                      "--batch", str(BATCH)])


def next_step(session):
    return onral_client.step(session, robot, truth, objects, ATTRIBUTES, SEED, NUM_QUERIES)


def test_accuracy(generation):
    """Test accuracy on a copy of the reference state (the reference itself is left as is)."""
    copy = "eval_%d" % generation
    shutil.copytree(os.path.join(work, "reference"), os.path.join(work, copy), ignore=shutil.ignore_patterns("lock"))
    with start(copy) as evaluation:
        return onral_client.evaluate(evaluation, robot, truth, test_queries)


# The uninterrupted session, with its test accuracy after pretraining and some retrainings.
session = start("reference")
outcomes, retrainings, accuracy = [], 0, {}
while True:
    status = session.status()
    if status["pending"] is None and status["generation"] in (0, 5, 10) and status["generation"] not in accuracy:
        session.close()
        accuracy[status["generation"]] = test_accuracy(status["generation"])
        session = start("reference")
    reply = next_step(session)
    if reply is None:
        break
    if "correct" in reply:
        outcomes.append(reply["correct"])
        retrainings += reply["retrained"] is not None
status = session.status()
if session.close() != 0:
    fail("onral-session did not end with status 0")
if len(outcomes) != NUM_QUERIES or status["labeled"] != NUM_QUERIES:
    fail("expected %d labeled queries, got %d" % (NUM_QUERIES, len(outcomes)))
if retrainings != NUM_QUERIES // BATCH or status["generation"] != NUM_QUERIES // BATCH:
    fail("expected %d retrainings, got %d" % (NUM_QUERIES // BATCH, retrainings))
print("session_e2e_test: test accuracy after 0, 50, 100 labeled queries: %.3f %.3f %.3f; %d instances added"
      % (accuracy[0], accuracy[5], accuracy[10], status["instances_added"]))


# The same session killed (SIGKILL) with a request in flight at fixed request counts, restarted
# on its state each time; the client resumes from the status.
kill_after = {5, 17, 18, 40, 63, 99, 150, 151, 152, 230}
session = start("killed")
requests, kills = 0, 0
while True:
    status = session.status()
    pending = status["pending"]
    if pending is None and status["labeled"] >= NUM_QUERIES:
        break
    requests += 1
    if requests in kill_after or (pending is not None and pending["waiting_for"] == "label" and
                                  status["labeled_since_retrain"] == BATCH - 1 and kills < 12 and requests % 3 == 0):
        # Send the request the status calls for, then kill before (or while) it is handled.
        if pending is None:
            obj, attrs = onral_client.plan_query(status["labeled"], objects, ATTRIBUTES, SEED)
            session.send_only({"cmd": "query", "object": obj, "attributes": attrs})
        elif pending["waiting_for"] == "observed":
            trial = 1000 + 60 * status["labeled"] + len(pending["steps"])
            session.send_only({"cmd": "observed", "trial_dir": robot.perform(pending["object"], pending["action"], trial)})
        else:
            session.send_only({"cmd": "label", "values": {a: truth[pending["object"]][a] for a in pending["attributes"]}})
        session.kill()
        kills += 1
        session = start("killed")
        continue
    next_step(session)
if session.close() != 0:
    fail("the restarted onral-session did not end with status 0")
print("session_e2e_test: %d kills" % kills)


def read(state, name):
    with open(os.path.join(work, state, name), "rb") as f:
        return f.read()


for name in ["session.json", "instances.jsonl", "gen_%d/observation_model.csv" % status["generation"]]:
    if read("reference", name) != read("killed", name):
        fail("%s of the killed session differs from the uninterrupted one's" % name)
keys = [(r["behavior"], r["object"], r["trial"]) for r in map(json.loads, read("killed", "instances.jsonl").splitlines())]
if len(keys) != len(set(keys)) or len(keys) != status["instances_added"]:
    fail("instances.jsonl holds %d instances (%d distinct), the status %d" % (len(keys), len(set(keys)),
                                                                              status["instances_added"]))
# A second session on a state in use is refused.
holder = start("killed")
holder.status()
second = subprocess.run([os.path.join(bin_dir, "onral-session"), "--state", os.path.join(work, "killed"),
                         "--dataset-dir", os.path.join(work, "ds")], input="", capture_output=True, text=True)
holder.close()
if second.returncode != 1 or "another onral-session is using it" not in second.stderr:
    fail("a second session on a held state: status %d, %r" % (second.returncode, second.stderr))
# Checked last, so the resume checks above run whatever the learning did.
if not accuracy[10] > accuracy[0]:
    fail("test accuracy did not rise: %.3f after pretraining, %.3f after 100 labeled queries" % (accuracy[0], accuracy[10]))
print("session_e2e_test: OK")
