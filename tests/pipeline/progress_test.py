#!/usr/bin/env python3
"""Tests of the experiment runs' progress lines (pipelines/progress.py) and of the run wrapper
(pipelines/run_step.sh, local executor) on hand-made run folders: the line's wording, the
count of runs already done, the estimate, failures with their log, and the bar on a terminal.
Usage: progress_test.py SOURCE_DIR (run by ctest as pipeline_progress_test)."""
import os
import pty
import subprocess
import sys
import tempfile
import time
import unittest

PIPELINES = os.path.join(sys.argv.pop(1) if len(sys.argv) > 1 else '.', 'pipelines')
sys.path.insert(0, PIPELINES)
import progress  # noqa: E402

CURVE = ('# {"provenance": {}}\nbatch,training_cost_hours,test_accuracy,mean_test_cost_seconds\n'
         '0,0,0.61,20\n1,0.3,0.7,20\n2,0.6,0.7314,20\n')


def write(path, text, mtime=None):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, 'w') as f:
        f.write(text)
    if mtime is not None:
        os.utime(path, (mtime, mtime))


class FormatTest(unittest.TestCase):
    def test_the_line_of_a_finished_run(self):
        line = progress.progress_line(37, 216, 'cy101_n2 itrs seed 4', 0, 31.2, (10, 0.7314), 9 * 60 + 10)
        self.assertEqual(line, '[ 37/216] cy101_n2 itrs seed 4: 0.731 after 10 batches (31 s), about 9 min left')
        self.assertEqual(progress.progress_line(1, 8, 'sweep a1_b40 seed 1', 0, 4, (1, 0.5), 20),
                         '[1/8] sweep a1_b40 seed 1: 0.500 after 1 batch (4 s), under a minute left')
        self.assertEqual(progress.progress_line(8, 8, 'x', 0, 75, (3, 0.8), 0),
                         '[8/8] x: 0.800 after 3 batches (1 min 15 s), all runs done')
        self.assertEqual(progress.progress_line(2, 10, 'x', 0, 5, None, 600),
                         '[ 2/10] x: finished (5 s), about 10 min left')

    def test_a_failed_run_names_its_log(self):
        self.assertEqual(progress.progress_line(3, 8, 'cy101_n1 itrs seed 2', 2, 1.4, None, 60, 'runs/x/log.txt'),
                         '[3/8] cy101_n1 itrs seed 2: failed (exit 2) after 1 s, log: runs/x/log.txt')

    def test_durations(self):
        self.assertEqual(progress.format_duration(59.4), '59 s')
        self.assertEqual(progress.format_duration(3599), '59 min 59 s')
        self.assertEqual(progress.format_duration(3900), '1 h 05 min')
        self.assertEqual(progress.format_left(29, 3), 'under a minute left')
        self.assertEqual(progress.format_left(90 * 60 + 20, 3), 'about 1 h 30 min left')
        self.assertEqual(progress.format_left(500, 0), 'all runs done')

    def test_estimate_is_this_makes_time_per_finished_run(self):
        # 2 runs side by side: 4 finished in 60 s, 6 left: 90 s.
        self.assertEqual(progress.estimate_left(60, 4, 6), 90)
        self.assertIsNone(progress.estimate_left(60, 0, 6))

    def test_bar(self):
        # 60 columns: 18 cells beside the 39 characters of text, half of them filled.
        self.assertEqual(progress.bar_line(5, 10, 2, 180, 60),
                         '[#########---------] 5/10 runs, 2 running, about 3 min left')
        self.assertTrue(progress.bar_line(0, 4, 0, None, 200).endswith('] 0/4 runs'))
        self.assertEqual(progress.bar_line(4, 4, 0, 0, 80).count('#'), 40)

    def test_final_batch_read_from_curve_csv(self):
        with tempfile.TemporaryDirectory() as d:
            write(f'{d}/curve.csv', CURVE)
            self.assertEqual(progress.read_final_batch(f'{d}/curve.csv'), (2, 0.7314))
            write(f'{d}/header_only.csv', 'batch,test_accuracy\n')
            self.assertIsNone(progress.read_final_batch(f'{d}/header_only.csv'))
            self.assertIsNone(progress.read_final_batch(f'{d}/missing.csv'))


class SessionTest(unittest.TestCase):
    """progress.py as run_step.sh calls it, on three runs: one up to date, one whose config is
    newer than its curve (make reruns it) and one never run."""

    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        d = self.d = self.tmp.name
        old, new = time.time() - 100, time.time() - 50
        write(f'{d}/config.json', '{}', old)
        write(f'{d}/newer_config.json', '{}', new)
        write(f'{d}/runs/done/curve.csv', CURVE, new)
        write(f'{d}/runs/stale/curve.csv', CURVE, old)
        self.runs = [f'{d}/runs/done/curve.csv', f'{d}/runs/stale/curve.csv', f'{d}/runs/new/curve.csv']
        write(f'{d}/progress/runs.txt', f'{self.runs[0]} {d}/config.json\n'
              f' {self.runs[1]} {d}/config.json {d}/newer_config.json\n {self.runs[2]} {d}/config.json\n')

    def tearDown(self):
        self.tmp.cleanup()

    def event(self, event, run, session='s1', *extra, stdout=subprocess.PIPE):
        return subprocess.run([sys.executable, os.path.join(PIPELINES, 'progress.py'), event, '--dir',
                               f'{self.d}/progress', '--session', session, '--run', run, *extra],
                              stdout=stdout, text=True, check=True).stdout

    def test_runs_up_to_date_count_as_done_and_are_said_once(self):
        self.assertEqual(self.event('start', self.runs[1]),
                         'progress: 1 of 3 runs already done (cached), 2 to run\n')
        self.assertEqual(self.event('start', self.runs[2]), '')
        write(self.runs[1], CURVE)  # the rerun rewrote its curve
        line = self.event('finish', self.runs[1], 's1', '--label', 'p stale seed 1', '--status', '0')
        self.assertRegex(line, r'^\[2/3\] p stale seed 1: 0\.731 after 2 batches \(\d+ s\), (under a minute|about \d+ min) left\n$')
        line = self.event('finish', self.runs[2], 's1', '--label', 'p new seed 1', '--status', '1', '--log', 'L.txt')
        self.assertRegex(line, r'^\[2/3\] p new seed 1: failed \(exit 1\) after \d+ s, log: L\.txt\n$')
        # Another make (session): its count starts afresh, now with 2 runs up to date.
        self.assertEqual(self.event('start', self.runs[2], 's2'),
                         'progress: 2 of 3 runs already done (cached), 1 to run\n')
        write(self.runs[2], CURVE)
        line = self.event('finish', self.runs[2], 's2', '--label', 'p new seed 1', '--status', '0')
        self.assertTrue(line.startswith('[3/3] p new seed 1: 0.731 after 2 batches ('), line)
        self.assertTrue(line.endswith('), all runs done\n'), line)

    def test_a_terminal_gets_the_bar(self):
        leader, follower = pty.openpty()
        self.event('start', self.runs[2], stdout=follower)
        self.event('start', self.runs[1], stdout=follower)
        write(self.runs[2], CURVE)
        self.event('finish', self.runs[2], 's1', '--label', 'p new seed 1', '--status', '0', stdout=follower)
        write(self.runs[1], CURVE)
        self.event('finish', self.runs[1], 's1', '--label', 'p stale seed 1', '--status', '0', stdout=follower)
        os.close(follower)
        out = b''
        while True:
            try:
                chunk = os.read(leader, 4096)
            except OSError:
                break
            if not chunk:
                break
            out += chunk
        os.close(leader)
        text = out.decode().replace('\r\n', '\n')
        # Each start redraws the bar (1 of 3 done, 1 then 2 running); each end clears it, prints
        # its line and redraws it while a run is still running; after the last, no bar.
        self.assertIn('\r\033[K[', text)
        self.assertIn('] 1/3 runs, 1 running\r', text)
        self.assertIn('] 1/3 runs, 2 running\r', text)
        self.assertIn('\r\033[K[2/3] p new seed 1: 0.731 after 2 batches', text)
        self.assertRegex(text, r'\] 2/3 runs, 1 running, (under a minute|about \d+ min) left\r')
        self.assertTrue(text.endswith('), all runs done\n\r\033[K'), repr(text[-80:]))


class RunStepTest(unittest.TestCase):
    """run_step.sh, local: the command's stderr in log.txt, its status kept, a failure's log shown."""

    def run_step(self, d, command):
        write(f'{d}/progress/runs.txt', f'{d}/run/curve.csv\n')
        return subprocess.run(['bash', os.path.join(PIPELINES, 'run_step.sh'), '--target', f'{d}/run/curve.csv',
                               '--label', 'p s seed 1', '--progress', f'{d}/progress', '--session', 's',
                               '--', 'sh', '-c', command], capture_output=True, text=True)

    def test_success(self):
        with tempfile.TemporaryDirectory() as d:
            result = self.run_step(d, f'echo working >&2; printf "{CURVE}" > {d}/run/curve.csv')
            self.assertEqual(result.returncode, 0, result.stderr)
            self.assertTrue(result.stdout.startswith('[1/1] p s seed 1: 0.731 after 2 batches ('), result.stdout)
            self.assertEqual(result.stderr, '')
            with open(f'{d}/run/log.txt') as f:
                self.assertEqual(f.read(), 'working\n')

    def test_failure_prints_its_log_and_keeps_the_status(self):
        with tempfile.TemporaryDirectory() as d:
            result = self.run_step(d, 'echo "onral-experiment: error: bad config" >&2; exit 3')
            self.assertEqual(result.returncode, 3)
            self.assertRegex(result.stdout, rf'^\[0/1\] p s seed 1: failed \(exit 3\) after \d+ s, log: {d}/run/log\.txt\n$')
            self.assertEqual(result.stderr, 'onral-experiment: error: bad config\n')


if __name__ == '__main__':
    unittest.main()
