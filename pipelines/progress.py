#!/usr/bin/env python3
"""Progress of the experiment runs of one make, called by run_step.sh when a run starts and
when it ends. Prints one line per finished run,

    [ 37/216] cy101_n2 itrs seed 4: 0.731 after 10 batches (31 s), about 9 min left

(the final batch's accuracy from the run's curve.csv, the run's wall time, what is left
estimated from this make's runs so far), and on a terminal a bar redrawn at every start and
end. Runs that are up to date count as done; the first start of a make says how many.

State, in DIR: runs.txt (written by experiments.mk: one line per run, its curve.csv then its
prerequisites) and events.log (JSON lines of this make's starts and ends, locked while read
and appended; a new make, another session id, starts it afresh).

Usage: progress.py start  --dir DIR --session ID --run CURVE
       progress.py finish --dir DIR --session ID --run CURVE --label TEXT --status RC [--log FILE]
"""
import argparse
import fcntl
import json
import os
import shutil
import sys
import time


def format_duration(seconds):
    """31 s, 4 min 12 s, 1 h 05 min: a run's wall time."""
    seconds = int(round(seconds))
    if seconds < 60:
        return f'{seconds} s'
    if seconds < 3600:
        return f'{seconds // 60} min {seconds % 60} s'
    return f'{seconds // 3600} h {seconds % 3600 // 60:02d} min'


def format_left(seconds, remaining):
    """What is left: 'about 9 min left', rounded to minutes (hours and minutes past one hour)."""
    if remaining == 0:
        return 'all runs done'
    minutes = int(round(seconds / 60))
    if minutes < 1:
        return 'under a minute left'
    if minutes < 60:
        return f'about {minutes} min left'
    return f'about {minutes // 60} h {minutes % 60:02d} min left'


def estimate_left(elapsed, finished, remaining):
    """Seconds left: this make's wall time per finished run (so runs side by side count) times
    the runs left. None before the first run ends."""
    if finished == 0:
        return None
    return elapsed / finished * remaining


def read_final_batch(curve_path):
    """(batch, test_accuracy) of the last row of a run's curve.csv, or None if unreadable."""
    try:
        with open(curve_path) as f:
            rows = [line.rstrip('\n').split(',') for line in f if line.strip() and not line.startswith('#')]
        if len(rows) < 2:
            return None
        header, last = rows[0], rows[-1]
        return int(last[header.index('batch')]), float(last[header.index('test_accuracy')])
    except (OSError, ValueError, IndexError):
        return None


def progress_line(done, total, label, status, seconds, final, left_seconds, log=None):
    """The line of one finished run (status 0) or of a failed one."""
    width = len(str(total))
    head = f'[{done:>{width}}/{total}] {label}: '
    if status != 0:
        return head + f'failed (exit {status}) after {format_duration(seconds)}, log: {log}'
    if final is None:
        result = 'finished'
    else:
        batch, accuracy = final
        result = f'{accuracy:.3f} after {batch} batch{"" if batch == 1 else "es"}'
    left = format_left(left_seconds or 0, total - done)
    return head + f'{result} ({format_duration(seconds)}), {left}'


def bar_line(done, total, running, left_seconds, columns):
    """The redrawn bar: [#####-----]  37/216 runs, 2 running, about 9 min left."""
    text = f' {done}/{total} runs'
    if running:
        text += f', {running} running'
    if left_seconds is not None:
        text += ', ' + format_left(left_seconds, total - done)
    cells = max(10, min(40, columns - len(text) - 3))
    filled = cells * done // total if total else cells
    return '[' + '#' * filled + '-' * (cells - filled) + ']' + text


def read_runs(path):
    """runs.txt: {curve.csv: [prerequisites]}, in order."""
    runs = {}
    with open(path) as f:
        for line in f:
            words = line.split()
            if words:
                runs[words[0]] = words[1:]
    return runs


def up_to_date(curve, prerequisites):
    """As make decides: curve.csv exists and no prerequisite is newer (or missing)."""
    try:
        mtime = os.stat(curve).st_mtime_ns
        return all(os.stat(p).st_mtime_ns <= mtime for p in prerequisites)
    except OSError:
        return False


class Session:
    """This make's events (events.log), read under an exclusive lock held until closed."""

    def __init__(self, folder, session):
        os.makedirs(folder, exist_ok=True)
        self.runs = read_runs(os.path.join(folder, 'runs.txt'))
        self.file = open(os.path.join(folder, 'events.log'), 'a+')
        fcntl.flock(self.file, fcntl.LOCK_EX)
        self.file.seek(0)
        self.events = [json.loads(line) for line in self.file if line.strip()]
        if not self.events or self.events[0].get('session') != session:
            self.file.truncate(0)
            self.events = []
        self.session = session

    def add(self, **event):
        event.update(session=self.session, time=time.time())
        self.file.write(json.dumps(event) + '\n')
        self.file.flush()
        self.events.append(event)
        return event

    def close(self):
        self.file.close()

    def counts(self):
        """(done, running, finished, seconds since the first start): done = runs finished
        here plus runs not started here that are up to date (make will skip them)."""
        started = {e['run'] for e in self.events if e['event'] == 'start'}
        ended = [e for e in self.events if e['event'] == 'finish']
        succeeded = {e['run'] for e in ended if e['status'] == 0}
        cached = sum(1 for run, prerequisites in self.runs.items()
                     if run not in started and up_to_date(run, prerequisites))
        running = len(started) - len({e['run'] for e in ended})
        elapsed = time.time() - self.events[0]['time'] if self.events else 0
        return len(succeeded & set(self.runs)) + cached, running, len(ended), elapsed


def draw_bar(session, out):
    """On a terminal: the bar on the last line while runs run, the cursor left at its start so
    that the next output overwrites it (experiments.mk's step lines clear it first)."""
    if not out.isatty():
        return
    done, running, finished, elapsed = session.counts()
    total = len(session.runs)
    out.write('\r\033[K')
    if running:
        columns = shutil.get_terminal_size((80, 24)).columns
        out.write(bar_line(done, total, running, estimate_left(elapsed, finished, total - done), columns) + '\r')
    out.flush()


def start(args, out):
    session = Session(args.dir, args.session)
    try:
        if not session.events:
            done, _, _, _ = session.counts()
            total = len(session.runs)
            if done:
                out.write(f'progress: {done} of {total} runs already done (cached), {total - done} to run\n')
        session.add(event='start', run=args.run)
        draw_bar(session, out)
    finally:
        session.close()


def finish(args, out):
    session = Session(args.dir, args.session)
    try:
        started = [e['time'] for e in session.events if e['event'] == 'start' and e['run'] == args.run]
        seconds = time.time() - started[-1] if started else 0
        session.add(event='finish', run=args.run, status=args.status)
        done, _, finished, elapsed = session.counts()
        total = len(session.runs)
        final = read_final_batch(args.run) if args.status == 0 else None
        line = progress_line(done, total, args.label, args.status, seconds, final,
                             estimate_left(elapsed, finished, total - done), args.log)
        if out.isatty():
            out.write('\r\033[K')
        out.write(line + '\n')
        draw_bar(session, out)
    finally:
        session.close()


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('event', choices=['start', 'finish'])
    parser.add_argument('--dir', required=True)
    parser.add_argument('--session', required=True)
    parser.add_argument('--run', required=True, help="the run's curve.csv, as in runs.txt")
    parser.add_argument('--label', default='')
    parser.add_argument('--status', type=int, default=0)
    parser.add_argument('--log')
    args = parser.parse_args()
    (start if args.event == 'start' else finish)(args, sys.stdout)


if __name__ == '__main__':
    main()
