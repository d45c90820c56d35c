#!/usr/bin/env python3
"""Chooses the panels' alpha and beta from the Fig. 6 sweep (ITRS on validation objects).

Reads SWEEP/a<alpha>_b<beta>/seed<s>/curve.csv for every cell and seed; the criterion is the
mean validation accuracy over all batches and seeds of a cell (the column test_accuracy, which
the sweep's config, "evaluate_on": "validation", fills with validation accuracy). The highest
mean wins; means equal to 9 decimals tie, and ties go to the smaller alpha, then the smaller
beta. Writes --out (chosen.json: the choice, the criterion and every cell's value; written last,
atomically: make's target) and --args (the make-ready `--set alpha=A --set beta=B`, rewritten
only when its content changes, so that a sweep rerun with the same choice reruns no panel).

  choose_alpha_beta.py --sweep DIR --alphas "0 1" --betas "0 40" --seeds "1 2" --out chosen.json --args chosen_args.txt
  choose_alpha_beta.py --args-from chosen.json --args chosen_args.txt   (only refresh the args)
"""
import argparse, json, os

from aggregate import read_csv

CRITERION = ('highest mean validation accuracy over all batches and seeds of a cell; means equal '
             'to 9 decimals tie, ties go to the smaller alpha, then the smaller beta')


def number(text):
    """A sweep value as JSON shows it: 4, not 4.0."""
    value = float(text)
    return int(value) if value.is_integer() else value


def cell_values(sweep, alphas, betas, seeds):
    """Every cell's mean accuracy over all its batches and seeds, with its counts."""
    cells = []
    for alpha in alphas:
        for beta in betas:
            values = []
            for seed in seeds:
                values += [float(r['test_accuracy']) for r in
                           read_csv(os.path.join(sweep, f'a{alpha}_b{beta}', f'seed{seed}', 'curve.csv'))]
            cells.append({'alpha': number(alpha), 'beta': number(beta),
                          'mean_accuracy': sum(values) / len(values), 'seeds': len(seeds),
                          'points': len(values)})
    return cells


def choose(cells):
    """The cell with the highest mean (rounded to 9 decimals), then the smallest alpha, beta."""
    if not cells:
        raise ValueError('choose_alpha_beta: no sweep cells')
    return min(cells, key=lambda c: (-round(c['mean_accuracy'], 9), c['alpha'], c['beta']))


def make_args(choice):
    return f"--set alpha={choice['alpha']} --set beta={choice['beta']}\n"


def write_atomically(path, text):
    tmp = path + '.tmp'
    with open(tmp, 'w') as f:
        f.write(text)
    os.replace(tmp, path)


def write_if_changed(path, text):
    """Keeps the file (and its time) when it already holds `text`."""
    if os.path.exists(path):
        with open(path) as f:
            if f.read() == text:
                return False
    write_atomically(path, text)
    return True


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--sweep', help='the sweep folder (a<alpha>_b<beta>/seed<s>/curve.csv)')
    ap.add_argument('--alphas', default='')
    ap.add_argument('--betas', default='')
    ap.add_argument('--seeds', default='')
    ap.add_argument('--out', help='chosen.json')
    ap.add_argument('--args', required=True, help='the file of make-ready args')
    ap.add_argument('--args-from', help='refresh --args from this chosen.json only')
    a = ap.parse_args()
    if a.args_from:
        with open(a.args_from) as f:
            write_if_changed(a.args, make_args(json.load(f)))
        return
    if not (a.sweep and a.out and a.alphas.split() and a.betas.split() and a.seeds.split()):
        ap.error('--sweep, --alphas, --betas, --seeds and --out are needed (or --args-from)')
    cells = cell_values(a.sweep, a.alphas.split(), a.betas.split(), a.seeds.split())
    choice = choose(cells)
    chosen = {'alpha': choice['alpha'], 'beta': choice['beta'], 'mean_accuracy': choice['mean_accuracy'],
              'criterion': CRITERION, 'make_args': make_args(choice).strip(), 'cells': cells}
    # chosen.json first (make's target for the choice), then the args: a make killed between
    # the two finds the args older than chosen.json and refreshes them from it.
    write_atomically(a.out, json.dumps(chosen, indent=1) + '\n')
    write_if_changed(a.args, make_args(choice))


if __name__ == '__main__':
    main()
