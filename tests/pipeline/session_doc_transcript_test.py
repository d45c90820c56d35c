#!/usr/bin/env python3
"""docs/session.md's worked transcript, replayed: the sh block after its marker (the dataset
folder, the robot's recording, the onral-session command line) is run as written in an empty
folder holding a link to the repository's pipelines/, with the build's binaries first on the
PATH; then the requests of the text block after it are sent to that session and every reply
compared with the one shown (live_transcript.py). No field of these replies varies from run
to run (the protocol has no timing field, the solver stops at its iteration limit, the
synthetic data is seeded) and the page shows every number to its shortest round-trip digits,
so each must agree to its last digit; no field is exempt. All data is generated here, none is
read from DATA_DIR, so the test has no skip.
Usage: session_doc_transcript_test.py SOURCE_DIR BIN_DIR WORK_DIR"""

import os
import re
import shutil
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import live_transcript  # noqa: E402

MARKER = "session_doc_transcript_test.py replays the transcript below"


def transcript(page):
    """The lines of the sh block and of the text block that follow the marker."""
    text = open(page).read()
    if MARKER not in text:
        sys.exit("%s: no line with the marker '%s'" % (page, MARKER))
    found = re.search(r"^```sh\n(.*?)^```\n.*?^```text\n(.*?)^```$",
                      text[text.index(MARKER):], re.S | re.M)
    if not found:
        sys.exit("%s: expected a ```sh block, then a ```text block after the marker" % page)
    return found.group(1).splitlines() + found.group(2).splitlines()


def main():
    src, bin_dir, work = (os.path.abspath(a) for a in sys.argv[1:4])
    page = os.path.join(src, "docs", "session.md")
    shell, command, exchanges = live_transcript.parse(transcript(page))
    if command is None or not exchanges:
        sys.exit("%s: the transcript has no onral-session line or no request" % page)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    os.chdir(work)
    os.symlink(os.path.join(src, "pipelines"), "pipelines")
    os.environ["PATH"] = bin_dir + os.pathsep + os.environ["PATH"]
    live_transcript.run_shell(shell)
    live_transcript.replay(command, exchanges, "docs/session.md transcript")
    print("docs/session.md transcript: %d shell lines run, %d requests replied as shown"
          % (len(shell), len(exchanges)))


if __name__ == "__main__":
    main()
