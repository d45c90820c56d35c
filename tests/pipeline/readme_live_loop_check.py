#!/usr/bin/env python3
"""README.md's live-loop transcript, replayed: the block after the live-loop marker is read as
shell lines (run as written), one onral-session command line, requests ("> {...}") and the
replies shown after them. The session is started with that command, sent each request, and
each reply compared with the one shown (live_transcript.py: the same keys; strings and
booleans equal; a number equal to the digits shown; "{...}" any object). The client block that
follows runs as written. Run from the folder the own-robot block ran in, binaries on the PATH.
Usage: readme_live_loop_check.py README.md"""

import os
import re
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import live_transcript  # noqa: E402

MARKER = "readme_own_robot_test.sh replays the live loop below"


def blocks(text):
    """The sh blocks after the marker."""
    start = text.index(MARKER)
    return re.findall(r"^```sh\n(.*?)^```$", text[start:], re.S | re.M)


def main():
    text = open(sys.argv[1]).read()
    transcript, client = blocks(text)[:2]
    shell, command, exchanges = live_transcript.parse(transcript.splitlines())
    if command is None or not exchanges:
        sys.exit("README.md: the live-loop block has no onral-session line or no request")
    live_transcript.run_shell(shell)
    live_transcript.replay(command, exchanges, "README.md live loop")
    subprocess.run(client, shell=True, check=True, stdout=subprocess.DEVNULL, executable="/bin/bash")
    print("README live loop: %d requests replied as shown; the client block ran" % len(exchanges))


if __name__ == "__main__":
    main()
