"""A written onral-session transcript, replayed against a real session (shared by the checks of
README.md's live loop and of docs/session.md's worked transcript).

A transcript is lines: shell lines (run as written), one `onral-session ...` command line,
requests (`> {...}`) and, after each, the reply shown. A reply matches the one shown when it
has the same keys, equal strings and booleans, every number equal to the digits shown, and
any object where "{...}" is shown."""

import json
import shlex
import subprocess
import sys


def parse(lines):
    """(shell lines, the onral-session command as argv, [[request, reply shown], ...])."""
    shell, command, exchanges = [], None, []
    for line in lines:
        if line.startswith("> "):
            exchanges.append([line[2:], None])
        elif line.startswith("{"):
            # "{...}" inside a reply stands for any object.
            exchanges[-1][1] = json.loads(line.replace("{...}", '"{...}"'))
        elif line.startswith("onral-session "):
            command = shlex.split(line)
        elif line.strip():
            shell.append(line)
    return shell, command, exchanges


def matches(shown, actual, path="reply"):
    """True, or a line saying where `actual` differs from `shown`."""
    if shown == "{...}":
        return isinstance(actual, dict) or "%s: expected an object, got %r" % (path, actual)
    if isinstance(shown, dict):
        if not isinstance(actual, dict) or set(shown) != set(actual):
            return "%s: keys %s shown, %s replied" % (
                path, sorted(shown), sorted(actual) if isinstance(actual, dict) else actual)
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


def run_shell(shell):
    """Runs the transcript's shell lines in order, as written; stops at the first that fails."""
    for line in shell:
        subprocess.run(line, shell=True, check=True, stdout=subprocess.DEVNULL)


def replay(command, exchanges, where):
    """Starts `command`, sends each request, exits naming `where` at the first reply that does
    not match the one shown, or when the session does not end with status 0."""
    session = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    for request, shown in exchanges:
        session.stdin.write(request + "\n")
        session.stdin.flush()
        line = session.stdout.readline()
        if not line:
            sys.exit("%s: onral-session ended (status %s) before replying to %s"
                     % (where, session.wait(), request))
        reply = json.loads(line)
        result = matches(shown, reply)
        if result is not True:
            sys.exit("%s: %s replied %s; %s" % (where, request, json.dumps(reply), result))
    session.stdin.close()
    if session.wait() != 0:
        sys.exit("%s: onral-session ended with status %d" % (where, session.returncode))
