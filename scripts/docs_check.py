#!/usr/bin/env python3
"""Regenerates the figures quoted in docs/ and README.md from the commands the pages give.

A checked figure is a page section of this shape: a marker line, the commands, the output.

    <!-- docs-check: NAME needs=ispy32 -->
    ```sh
    onral-import ispy32 --source $DATA_DIR/ispy32 --out out/ispy32
    ```
    ```text
    what the commands print on stdout, exactly
    ```

The commands run in bash (-e -u -o pipefail) in a scratch folder that holds a link to the
repository's pipelines/, with the build's binaries first on the PATH and DATA_DIR set; their
stdout must equal the text block. `needs=` names folders of DATA_DIR the block reads: without
them the block is skipped (reported). Exit status 1 if any block differs or fails, 77 if every
block was skipped, else 0.
"""
import argparse, difflib, os, re, shutil, subprocess, sys

MARKER = re.compile(r'^<!-- docs-check: (\S+)((?: \S+=\S+)*) -->$')


def blocks(path):
    """(name, options, commands, expected, line) of every marked section of a page."""
    lines = open(path).read().split('\n')
    found = []
    for i, line in enumerate(lines):
        m = MARKER.match(line)
        if not m:
            continue
        options = dict(o.split('=', 1) for o in m.group(2).split())
        fences = []
        j = i + 1
        while j < len(lines) and len(fences) < 2:
            if lines[j] in ('```sh', '```text'):
                start = j + 1
                end = lines.index('```', start)
                fences.append((lines[j][3:], '\n'.join(lines[start:end])))
                j = end
            elif lines[j].strip() and not fences:
                break
            j += 1
        if [kind for kind, _ in fences] != ['sh', 'text']:
            raise SystemExit(f'{path}:{i + 1}: docs-check {m.group(1)}: expected a ```sh block, then a ```text block')
        found.append((m.group(1), options, fences[0][1], fences[1][1], i + 1))
    return found


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--source', required=True, help='the repository')
    ap.add_argument('--bin', required=True, help="the build's bin/ folder")
    ap.add_argument('--data-dir', default='', help='the published datasets (DATA_DIR)')
    ap.add_argument('--work', required=True, help='scratch folder (emptied)')
    ap.add_argument('--only', default='', help='comma list of block names to run (default all)')
    a = ap.parse_args()
    pages = [os.path.join(a.source, 'README.md')] + sorted(
        os.path.join(a.source, 'docs', p) for p in os.listdir(os.path.join(a.source, 'docs')) if p.endswith('.md'))
    only = set(filter(None, a.only.split(',')))
    failed = checked = skipped = 0
    for page in pages:
        for name, options, commands, expected, line in blocks(page):
            if only and name not in only:
                continue
            where = f'{os.path.relpath(page, a.source)}:{line}: {name}'
            needs = [n for n in options.get('needs', '').split(',') if n]
            missing = [n for n in needs if not (a.data_dir and os.path.isdir(os.path.join(a.data_dir, n)))]
            if missing:
                print(f'{where}: skipped (DATA_DIR has no {", ".join(missing)})')
                skipped += 1
                continue
            work = os.path.join(a.work, name)
            shutil.rmtree(work, ignore_errors=True)
            os.makedirs(work)
            os.symlink(os.path.join(os.path.abspath(a.source), 'pipelines'), os.path.join(work, 'pipelines'))
            env = dict(os.environ, PATH=os.path.abspath(a.bin) + os.pathsep + os.environ.get('PATH', ''),
                       DATA_DIR=os.path.abspath(a.data_dir) if a.data_dir else '', OUT_DIR='out')
            run = subprocess.run(['bash', '-euo', 'pipefail', '-c', commands], cwd=work, env=env,
                                 capture_output=True, text=True)
            checked += 1
            if run.returncode != 0:
                failed += 1
                print(f'{where}: the commands failed (exit {run.returncode}):\n{run.stderr}')
            elif run.stdout.rstrip('\n') != expected.rstrip('\n'):
                failed += 1
                diff = difflib.unified_diff(expected.rstrip('\n').split('\n'), run.stdout.rstrip('\n').split('\n'),
                                            'in the page', 'regenerated', lineterm='')
                print(f'{where}: differs from the page:\n' + '\n'.join(diff))
            else:
                print(f'{where}: same')
    print(f'docs-check: {checked} checked, {failed} differ or failed, {skipped} skipped')
    if failed:
        return 1
    return 77 if skipped and not checked else 0  # 77: ctest's "skipped"


if __name__ == '__main__':
    sys.exit(main())
