#!/usr/bin/env python3
"""End to end: onral-session for 120 queries with the synthetic robot answering every action
(onral-synth trial), through the example client. Checks that the labels make the answers
better (the same held-out queries, answered before and after, compared query by query), and
that a session SIGKILLed in the middle of requests (retrainings included) and restarted ends
byte for byte where an uninterrupted one does: no instance lost or added twice. Every limit
is a count, none a time. Usage: session_e2e_test.py SOURCE_DIR BIN_DIR WORK_DIR"""

import json
import math
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.join(sys.argv[1], "examples"))
import onral_client  # noqa: E402

src, bin_dir, work = sys.argv[1:4]
NUM_QUERIES = 120
BATCH = 10
SEED = 5
ATTRIBUTES = ["full", "heavy", "red"]
KILLED_QUERIES = 60     # the killed run's length: six retrainings, half the reference's queries
PRETRAIN_OBJECTS = 8   # obj_001..obj_008: few, so the start is weak and the labels have room to help
TRAIN_LAST = "obj_032"  # obj_009..obj_032: the objects the queries ask about
NUM_OBJECTS = 72        # obj_033..obj_072 held out: 40 objects x 3 attributes = 120 test queries
# The sign test's level: the held-out queries that became right must outnumber those that
# became wrong so clearly that equal odds either way (labels that do not help) would give as
# many or more with probability below this.
SIGN_TEST_P = 0.05


def fail(message):
    print("FAIL: " + message, file=sys.stderr)
    sys.exit(1)


def run(*args):
    subprocess.run([os.path.join(bin_dir, args[0])] + list(args[1:]), check=True, cwd=work,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


shutil.rmtree(work, ignore_errors=True)
os.makedirs(work)
# What the robot knew before, as the loop's pretraining leaves it: each behavior performed once
# on each of a few objects. Each attribute needs its own behavior, reached through others: red
# by look, heavy by lift (after grasp), full by shake (after grasp and lift).
run("onral-synth", "--out", "rec", "--objects", str(PRETRAIN_OBJECTS), "--trials", "1", "--seed", str(SEED),
    "--behaviors", "look,grasp,lift,shake", "--quiet")
run("onral-extract", "--recordings", "rec", "--out", "ds", "--behaviors", "look", "--modalities", "color")
run("onral-extract", "--recordings", "rec", "--out", "ds", "--behaviors", "grasp,lift,shake", "--modalities",
    "audio,haptics")
shutil.copy(os.path.join(src, "pipelines", "synth_costs.csv"), os.path.join(work, "ds", "costs.csv"))
with open(os.path.join(work, "attributes.txt"), "w") as f:
    f.write("\n".join(ATTRIBUTES) + "\n")
run("onral-learn", "run", "--dataset-dir", "ds", "--attributes", "attributes.txt", "--folds", "3")
# The truth of the objects the robot meets (onral-synth makes the same first objects whatever
# --objects says, so the pretraining ones are among them).
run("onral-synth", "--out", "truth", "--objects", str(NUM_OBJECTS), "--trials", "1", "--seed", str(SEED),
    "--behaviors", "look", "--quiet")
truth = onral_client.read_labels(os.path.join(work, "truth", "labels.csv"))
pretrained = sorted(truth)[:PRETRAIN_OBJECTS]
objects = sorted(o for o in truth if pretrained[-1] < o <= TRAIN_LAST)
test_queries = [(o, [a]) for o in sorted(truth) if o > TRAIN_LAST for a in ATTRIBUTES]
robot = onral_client.SynthRobot(bin_dir, os.path.join(work, "live"), NUM_OBJECTS, SEED)


def start(state):
    return onral_client.OnralSession([os.path.join(bin_dir, "onral-session"), "--state", os.path.join(work, state),
                                      "--dataset-dir", os.path.join(work, "ds"), "--config",
                                      os.path.join(src, "pipelines", "configs", "synth_n1.json"),
                                      "--batch", str(BATCH)])


def next_step(session):
    return onral_client.step(session, robot, truth, objects, ATTRIBUTES, SEED, NUM_QUERIES)


def answers_right(name):
    """Each test query answered right or not, on a copy of the reference state (the reference
    itself is left as is: evaluation queries are cancelled, but they would count as queries)."""
    shutil.copytree(os.path.join(work, "reference"), os.path.join(work, name), ignore=shutil.ignore_patterns("lock"))
    with start(name) as evaluation:
        return onral_client.answers_right(evaluation, robot, truth, test_queries)


def sign_test_p(better, worse):
    """One-sided sign test: P(at least `better` of better + worse fair coin flips)."""
    n = better + worse
    return sum(math.comb(n, k) for k in range(better, n + 1)) / 2 ** n


# The uninterrupted session: held-out answers after pretraining (generation 0), then all its
# queries labeled, then the held-out answers again.
session = start("reference")
session.close()
before = answers_right("eval_before")
session = start("reference")
outcomes, retrainings = [], 0
while True:
    if len(outcomes) == KILLED_QUERIES and session.status()["pending"] is None:
        # Where the killed run below must end: a copy between two requests (each reply follows
        # the write of its state, so the state is whole), without the lock.
        shutil.copytree(os.path.join(work, "reference"), os.path.join(work, "reference_%d" % KILLED_QUERIES),
                        ignore=shutil.ignore_patterns("lock"))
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
after = answers_right("eval_after")
better = sum(not b and a for b, a in zip(before, after))
worse = sum(b and not a for b, a in zip(before, after))
p_value = sign_test_p(better, worse)
print("session_e2e_test: %d held-out queries right after pretraining, %d after %d labeled queries "
      "(of %d): %d became right, %d became wrong, sign test p = %.2g; %d instances added, %d answered right"
      % (sum(before), sum(after), NUM_QUERIES, len(test_queries), better, worse, p_value,
         status["instances_added"], sum(outcomes)))


# The same session killed (SIGKILL) with a request in flight at fixed request counts, and
# with the label that retrains in flight, restarted on its state each time; the client resumes
# from the status. It runs KILLED_QUERIES queries and is compared with the reference's copy.
kill_after = {5, 17, 18, 40, 63, 99, 150, 151, 152, 190}
session = start("killed")
requests, kills = 0, 0
while True:
    status = session.status()
    pending = status["pending"]
    if pending is None and status["labeled"] >= KILLED_QUERIES:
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
if status["generation"] != KILLED_QUERIES // BATCH:
    fail("the killed run ended at generation %d, not %d" % (status["generation"], KILLED_QUERIES // BATCH))
print("session_e2e_test: %d kills in %d requests" % (kills, requests))


def read(state, name):
    with open(os.path.join(work, state, name), "rb") as f:
        return f.read()


for name in ["session.json", "instances.jsonl", "gen_%d/observation_model.csv" % status["generation"]]:
    if read("reference_%d" % KILLED_QUERIES, name) != read("killed", name):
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
if not (better > worse and p_value < SIGN_TEST_P):
    fail("the labels did not make the held-out answers better: %d became right, %d became wrong (sign test "
         "p = %.2g, needed < %g)" % (better, worse, p_value, SIGN_TEST_P))
print("session_e2e_test: OK")
