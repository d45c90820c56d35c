#!/usr/bin/env python3
"""Aggregates the On-RAL runs: mean and 95% interval of every learning curve (Fig. 4), per-attribute
accuracy at a 2-hour training budget (Fig. 5), the alpha x beta sweep (Fig. 6) and trial traces
(Tables II-III). Writes gnuplot data files and summary.json into --out."""
import argparse, json, math, os

T975 = {1: 12.71, 2: 4.30, 3: 3.18, 4: 2.78, 5: 2.57, 6: 2.45, 7: 2.36, 8: 2.31, 9: 2.26, 10: 2.23,
        15: 2.13, 20: 2.09, 30: 2.04}

def t975(df):
    if df <= 0: return float('nan')
    keys = sorted(k for k in T975 if k <= df)
    return T975[keys[-1]] if df < 30 else 1.96

def mean_ci(values):
    n = len(values)
    m = sum(values) / n
    if n < 2: return m, m, m
    sd = math.sqrt(sum((v - m) ** 2 for v in values) / (n - 1))
    h = t975(n - 1) * sd / math.sqrt(n)
    return m, m - h, m + h

def read_csv(path):
    rows = []
    with open(path) as f:
        lines = [l.strip() for l in f if l.strip() and not l.startswith('#')]
    header = lines[0].split(',')
    for l in lines[1:]:
        rows.append(dict(zip(header, l.split(','))))
    return rows

def main():
    ap = argparse.ArgumentParser()
    for k in ['root', 'panels', 'strategies', 'seeds', 'sweep-alphas', 'sweep-betas', 'sweep-seeds', 'out']:
        ap.add_argument('--' + k, default='')
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    summary = {'panels': {}, 'fig5': {}, 'fig5_ci': {}, 'fig6': {}, 'fig6_mean': {}, 'traces': []}
    mean_curve_rows = []
    for panel in a.panels.split():
        summary['panels'][panel] = {}
        for st in a.strategies.split():
            curves = [read_csv(f'{a.root}/runs/{panel}/{st}/seed{s}/curve.csv') for s in a.seeds.split()]
            nb = min(len(c) for c in curves)
            rows = []
            for b in range(nb):
                hours = sum(float(c[b]['training_cost_hours']) for c in curves) / len(curves)
                acc = mean_ci([float(c[b]['test_accuracy']) for c in curves])
                cost = sum(float(c[b]['mean_test_cost_seconds']) for c in curves) / len(curves)
                rows.append({'batch': b, 'hours': hours, 'accuracy': acc[0], 'lo': acc[1], 'hi': acc[2], 'cost': cost})
            with open(f'{a.out}/fig4_{panel}_{st}.dat', 'w') as f:
                f.write('# batch hours accuracy lo hi mean_test_cost_seconds\n')
                for r in rows:
                    f.write(f"{r['batch']} {r['hours']:.6g} {r['accuracy']:.6g} {r['lo']:.6g} {r['hi']:.6g} {r['cost']:.6g}\n")
            runs = [json.load(open(f'{a.root}/runs/{panel}/{st}/seed{s}/run.json')) for s in a.seeds.split()]
            start = mean_ci([float(c[0]['test_accuracy']) for c in curves])
            majority = mean_ci([r.get('majority_rate', float('nan')) for r in runs])
            # Theta (what the planner believes) beside the observations' accuracy on test objects,
            # weighted by how often the policy used each (attribute, behavior), at the last batch.
            theta = test = weight = 0.0
            for s in a.seeds.split():
                path = f'{a.root}/runs/{panel}/{st}/seed{s}/observation_check.csv'
                if not os.path.exists(path): continue
                for r in read_csv(path):
                    if int(r['batch']) != nb - 1 or not r.get('test_accuracy'): continue
                    n = sum(int(r[k]) for k in ['test_tp', 'test_fp', 'test_fn', 'test_tn'])
                    theta += n * float(r['theta_accuracy']); test += n * float(r['test_accuracy']); weight += n
            check = {'theta_accuracy': theta / weight, 'test_accuracy': test / weight} if weight else None
            mean_curve_rows.extend((panel, st, r['hours'], r['accuracy']) for r in rows)
            summary['panels'][panel][st] = {'rows': rows, 'seeds': len(curves), 'start_ci': start,
                                            'majority': majority, 'observation_check': check}
        # Fig. 5: per-attribute accuracy at the first batch reaching 2 training hours (or the last).
        if panel.endswith('_n1'):
            per = {}
            for st in a.strategies.split():
                per[st] = {}
                for s in a.seeds.split():
                    rows = read_csv(f'{a.root}/runs/{panel}/{st}/seed{s}/attribute_accuracy.csv')
                    batches = sorted({int(r['batch']) for r in rows})
                    pick = next((b for b in batches if any(float(r['training_cost_hours']) >= 2 and int(r['batch']) == b for r in rows)), batches[-1])
                    for r in rows:
                        if int(r['batch']) == pick:
                            per[st].setdefault(r['attribute'], []).append(float(r['accuracy']))
            attrs = sorted(per.get('itrs', next(iter(per.values()))).keys(),
                           key=lambda x: -sum(per.get('itrs', {}).get(x, [0])) / max(1, len(per.get('itrs', {}).get(x, [1]))))
            with open(f'{a.out}/fig5_{panel}.dat', 'w') as f:
                f.write('# attribute ' + ' '.join(a.strategies.split()) + '\n')
                for attr in attrs:
                    f.write(attr + ' ' + ' '.join(f"{sum(per[st][attr]) / len(per[st][attr]):.6g}" for st in a.strategies.split()) + '\n')
            summary['fig5'][panel] = {st: {x: sum(v) / len(v) for x, v in per[st].items()} for st in per}
            summary['fig5_ci'][panel] = {st: {x: mean_ci(v) for x, v in per[st].items()} for st in per}
    # Fig. 6: sweep, mean accuracy at early, middle, late batches.
    alphas, betas = a.sweep_alphas.split(), a.sweep_betas.split()
    if alphas:
        for phase in ['early', 'middle', 'late']:
            grid = {}
            for al in alphas:
                for be in betas:
                    curves = [read_csv(f'{a.root}/sweep/a{al}_b{be}/seed{s}/curve.csv') for s in a.sweep_seeds.split()]
                    nb = min(len(c) for c in curves)
                    b = {'early': 1 if nb > 1 else 0, 'middle': nb // 2, 'late': nb - 1}[phase]
                    grid[(al, be)] = sum(float(c[b]['test_accuracy']) for c in curves) / len(curves)
            with open(f'{a.out}/fig6_{phase}.dat', 'w') as f:
                f.write('# alpha_index beta_index accuracy alpha beta\n')
                for i, al in enumerate(alphas):
                    for j, be in enumerate(betas):
                        f.write(f'{i} {j} {grid[(al, be)]:.6g} {al} {be}\n')
                    f.write('\n')
            summary['fig6'][phase] = {f'a{al}_b{be}': v for (al, be), v in grid.items()}
        # The mean over every batch and seed of each cell (the area under its curve): the
        # number the panels' alpha and beta are chosen by (docs/experiments.md).
        for al in alphas:
            for be in betas:
                curves = [read_csv(f'{a.root}/sweep/a{al}_b{be}/seed{s}/curve.csv') for s in a.sweep_seeds.split()]
                summary['fig6_mean'][f'a{al}_b{be}'] = mean_ci(
                    [sum(float(r['test_accuracy']) for r in c) / len(c) for c in curves])
        summary['fig6_axes'] = {'alphas': alphas, 'betas': betas}
    # Traces: an early and a late ITRS training trial of the same query, seed 1 of the first N=1 panel.
    n1 = [p for p in a.panels.split() if p.endswith('_n1')]
    if n1:
        path = f'{a.root}/runs/{n1[0]}/itrs/seed{a.seeds.split()[0]}/trials.jsonl'
        trials = [json.loads(l) for l in open(path)][1:]
        trials = [t for t in trials if t.get('phase') == 'train']
        if trials:
            last = max(t['batch'] for t in trials)
            early = [t for t in trials if t['batch'] <= 1]
            late = [t for t in trials if t['batch'] == last]
            pair = None
            for e in early:
                for l in late:
                    if e['query'] == l['query'] and e['object'] == l['object']:
                        pair = (e, l); break
                if pair: break
            if not pair:
                for e in early:
                    for l in late:
                        if e['query'] == l['query']:
                            pair = (e, l); break
                    if pair: break
            if pair: summary['traces'] = list(pair)
    with open(f'{a.out}/mean_curves.csv', 'w') as f:
        f.write('panel,strategy,hours,accuracy\n')
        for panel, st, h, acc in mean_curve_rows:
            f.write(f'{panel},{st},{h:.6g},{acc:.6g}\n')
    # summary.json is make's target: written last, under a temporary name and renamed, so that a
    # run killed while writing it leaves no half file that looks finished.
    tmp = f'{a.out}/summary.json.tmp'
    with open(tmp, 'w') as f:
        json.dump(summary, f, indent=1)
    os.replace(tmp, f'{a.out}/summary.json')

if __name__ == '__main__':
    main()
