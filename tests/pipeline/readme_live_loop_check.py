#!/usr/bin/env python3
"""README.md's live-loop transcript, replayed: the block after the live-loop marker is read as
shell lines (run as written), one onral-session command line, requests ("> {...}") and the
replies shown after them. The session is started with that command, sent each request, and
each reply compared with the one shown: the same keys; strings and booleans equal; a number
equal to the digits shown; "{...}" any object. The client block that follows runs as written.
Run from the folder the own-robot block ran in, binaries on the PATH.
Usage: readme_live_loop_check.py README.md"""

import json
import re
import shlex
import subprocess
import sys

MARKER = "readme_own_robot_test.sh replays the live loop below"


def blocks(text):
    """The sh blocks after the marker."""
    start = text.index(MARKER)
    return re.findall(r"^```sh\n(.*?)^```$", text[start:], re.S | re.M)


def matches(shown, actual, path="reply"):
    if shown == "{...}":
        return isinstance(actual, dict) or "%s: expected an object, got %r" % (path, actual)
    if isinstance(shown, dict):
        if not isinstance(actual, dict) or set(shown) != set(actual):
            return "%s: keys %s shown, %s replied" % (path, sorted(shown), sorted(actual) if isinstance(actual, dict) else actual)
        for key in shown:
            result = matches(shown[key], actual[key], path + "." + key)
            if result is not True:
                return result
        return True
    if isinstance(shown, list):
        if not isinstance(actual, list) or len(shown) != len(actual):
            return "%s: %r shown, %r replied" % (path, shown, actual)
        for i, (s, a) in enumerate(zip(shown, actual)):
            result = matches(s, a, "%s[%d]" % (path, i))
            if result is not True:
                return result
        return True
    if isinstance(shown, float) and not isinstance(actual, bool) and isinstance(actual, (int, float)):
        digits = len(repr(shown).split(".")[1]) if "." in repr(shown) else 0
        return round(actual, digits) == shown or "%s: %r shown, %r replied" % (path, shown, actual)
    return shown == actual or "%s: %r shown, %r replied" % (path, shown, actual)


def main():
    text = open(sys.argv[1]).read()
    transcript, client = blocks(text)[:2]
    command, exchanges = None, []
    for line in transcript.splitlines():
        if line.startswith("> "):
            exchanges.append([line[2:], None])
        elif line.startswith("{"):
            # "{...}" inside a reply stands for any object.
            exchanges[-1][1] = json.loads(line.replace('{...}', '"{...}"'))
        elif line.startswith("onral-session "):
            command = shlex.split(line)
        elif line.strip():
            subprocess.run(line, shell=True, check=True, stdout=subprocess.DEVNULL)
    if command is None or not exchanges:
        sys.exit("README.md: the live-loop block has no onral-session line or no request")
    session = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    for request, shown in exchanges:
        session.stdin.write(request + "\n")
        session.stdin.flush()
        reply = json.loads(session.stdout.readline())
        result = matches(shown, reply)
        if result is not True:
            sys.exit("README.md live loop: %s replied %s; %s" % (request, json.dumps(reply), result))
    session.stdin.close()
    if session.wait() != 0:
        sys.exit("README.md live loop: onral-session ended with status %d" % session.returncode)
    subprocess.run(client, shell=True, check=True, stdout=subprocess.DEVNULL, executable="/bin/bash")
    print("README live loop: %d requests replied as shown; the client block ran" % len(exchanges))


if __name__ == "__main__":
    main()
