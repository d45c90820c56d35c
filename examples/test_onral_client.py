#!/usr/bin/env python3
"""Tests of the example client against the real tools: a small learned synthetic set, then the
client's requests and replies (errors raised as SessionError, a query to its label, cancel,
status) and its resumable step(). Usage: test_onral_client.py SOURCE_DIR BIN_DIR WORK_DIR"""

import os
import shutil
import subprocess
import sys
import unittest

SRC, BIN, WORK = sys.argv[1:4]
sys.path.insert(0, os.path.join(SRC, "examples"))
import onral_client  # noqa: E402


def tool(*args):
    subprocess.run([os.path.join(BIN, args[0])] + list(args[1:]), check=True, cwd=WORK,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


class ClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        shutil.rmtree(WORK, ignore_errors=True)
        os.makedirs(WORK)
        tool("onral-synth", "--out", "rec", "--objects", "12", "--trials", "2", "--seed", "5", "--behaviors",
             "look,lift", "--quiet")
        tool("onral-extract", "--recordings", "rec", "--out", "ds", "--behaviors", "look", "--modalities", "color")
        tool("onral-extract", "--recordings", "rec", "--out", "ds", "--behaviors", "lift", "--modalities", "haptics")
        shutil.copy(os.path.join(SRC, "pipelines", "synth_costs.csv"), os.path.join(WORK, "ds", "costs.csv"))
        with open(os.path.join(WORK, "attributes.txt"), "w") as f:
            f.write("red\nheavy\n")
        tool("onral-learn", "run", "--dataset-dir", "ds", "--attributes", "attributes.txt", "--folds", "3")
        cls.truth = onral_client.read_labels(os.path.join(WORK, "rec", "labels.csv"))
        cls.robot = onral_client.SynthRobot(BIN, os.path.join(WORK, "live"), 12, 5)

    def start(self, state):
        return onral_client.OnralSession([os.path.join(BIN, "onral-session"), "--state", os.path.join(WORK, state),
                                          "--dataset-dir", os.path.join(WORK, "ds"), "--batch", "2"])

    def test_errors_are_raised_and_change_nothing(self):
        with self.start("errors") as s:
            before = s.status()
            with self.assertRaisesRegex(onral_client.SessionError, "no query is pending"):
                s.failed()
            with self.assertRaisesRegex(onral_client.SessionError, '"blue" is not a learned attribute'):
                s.query("obj_001", ["blue"])
            with self.assertRaisesRegex(onral_client.SessionError, "unknown command 'jump'"):
                s.request({"cmd": "jump"})
            self.assertEqual(s.status(), before)

    def test_query_to_label_learns_and_retrains_after_the_batch(self):
        with self.start("loop") as s:
            added = 0
            for q in range(2):
                reply = s.query("obj_003", ["red"])
                for k in range(60):
                    if "action" not in reply:
                        break
                    reply = s.observed(self.robot.perform("obj_003", reply["action"], 100 + 10 * q + k))
                self.assertIn(reply["answer"]["red"], (True, False))
                with self.assertRaisesRegex(onral_client.SessionError, "values.red': expected true or false"):
                    s.label({"red": 1})
                result = s.label({"red": self.truth["obj_003"]["red"]})
                added += result["added"]
                self.assertEqual(result["retrained"] is not None, q == 1)
                self.assertIn("look", result["theta"]["red"])
            status = s.status()
            self.assertEqual((status["labeled"], status["generation"], status["instances_added"]), (2, 1, added))

    def test_synth_trial_is_the_batch_trial(self):
        for obj, behavior in [("obj_002", "lift"), ("obj_011", "look")]:
            folder = self.robot.perform(obj, behavior, 2)
            batch = os.path.join(WORK, "rec", obj, behavior, "trial_2")
            names = sorted(os.path.relpath(os.path.join(d, f), batch) for d, _, fs in os.walk(batch) for f in fs)
            self.assertEqual(names, sorted(os.path.relpath(os.path.join(d, f), folder)
                                           for d, _, fs in os.walk(folder) for f in fs))
            for name in names:
                with open(os.path.join(batch, name), "rb") as a, open(os.path.join(folder, name), "rb") as b:
                    self.assertEqual(a.read(), b.read(), name)
        bad = subprocess.run([os.path.join(BIN, "onral-synth"), "trial", "--out", os.path.join(WORK, "live"),
                              "--object", "obj_013", "--behavior", "look", "--trial", "1", "--objects", "12"],
                             capture_output=True, text=True)
        self.assertEqual(bad.returncode, 2)
        self.assertIn("object 'obj_013' is not one of the 12 objects", bad.stderr)

    def test_cancel_learns_nothing(self):
        with self.start("cancel") as s:
            s.query("obj_004", ["heavy"])
            self.assertEqual(s.cancel()["cancelled"], "obj_004")
            status = s.status()
            self.assertEqual((status["pending"], status["labeled"], status["instances_added"]), (None, 0, 0))

    def test_step_resumes_from_the_status(self):
        objects = sorted(self.truth)
        with self.start("steps") as s:
            for _ in range(3):
                onral_client.step(s, self.robot, self.truth, objects, ["red"], 5, 2)
        with self.start("steps") as s:  # a new process on the same state goes on
            while onral_client.step(s, self.robot, self.truth, objects, ["red"], 5, 2) is not None:
                pass
            self.assertEqual(s.status()["labeled"], 2)


if __name__ == "__main__":
    unittest.main(argv=[sys.argv[0], "-v"])
