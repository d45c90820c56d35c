#!/usr/bin/env python3
"""Aggregates the On-RAL runs: mean and 95% interval of every learning curve (Fig. 4) with the
calibration of each strategy (final ECE, mean belief in the answer, fitted reliability, pooled
reliability diagram), positive-reward steps, the count of ITRS points above both baselines at
equal training cost, per-attribute accuracy at a 2-hour training budget (Fig. 5), the alpha x
beta sweep on validation objects and its choice (Fig. 6) and trial traces (Tables II-III).
Strategies or seeds without runs, and run.json fields a run lacks, are left out. Writes gnuplot
data files and summary.json into --out."""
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

def interpolate(rows, hours):
    """A mean curve's accuracy at a training cost, linear between its batches; None outside."""
    for a, b in zip(rows, rows[1:]):
        if a['hours'] <= hours <= b['hours']:
            w = 0.0 if b['hours'] == a['hours'] else (hours - a['hours']) / (b['hours'] - a['hours'])
            return a['accuracy'] + w * (b['accuracy'] - a['accuracy'])
    if len(rows) == 1 and rows[0]['hours'] == hours:
        return rows[0]['accuracy']
    return None


def count_above_at_equal_cost(rows, baselines):
    """The paper's x-axis is the cumulative training cost: each of `rows`' batch points is
    compared with every baseline's mean curve interpolated at the same cost; points outside a
    baseline's cost range are not compared. Returns (points above all baselines, compared)."""
    above = compared = 0
    for row in rows:
        values = [interpolate(b, row['hours']) for b in baselines]
        if not baselines or any(v is None for v in values):
            continue
        compared += 1
        above += all(row['accuracy'] > v for v in values)
    return above, compared


def pooled_calibration(tables, batch):
    """The reliability-diagram data of one batch pooled over seeds: per bin the count-weighted
    mean belief and accuracy and the total count. `tables`: calibration.csv rows per seed."""
    bins = {}
    for rows in tables:
        for r in rows:
            if int(r['batch']) != batch:
                continue
            n = int(r['count'])
            b = bins.setdefault(int(r['bin']), [0.0, 0.0, 0])
            b[0] += n * float(r['mean_belief']); b[1] += n * float(r['accuracy']); b[2] += n
    return [{'bin': k, 'mean_belief': v[0] / v[2], 'accuracy': v[1] / v[2], 'count': v[2]}
            for k, v in sorted(bins.items()) if v[2] > 0]


def batch_field(runs, index, key):
    """Mean and 95% interval over seeds of a run.json batches[index] field; None if a run lacks it."""
    values = []
    for r in runs:
        batches = r.get('batches', [])
        if index >= len(batches) or batches[index].get(key) is None:
            return None
        values.append(float(batches[index][key]))
    return mean_ci(values) if values else None


def batches_mean_field(runs, count, key):
    """Mean and 95% interval over seeds of each run's mean of a field over its first `count` batches."""
    values = []
    for r in runs:
        batches = r.get('batches', [])[:count]
        if len(batches) < count or any(b.get(key) is None for b in batches):
            return None
        values.append(sum(float(b[key]) for b in batches) / count)
    return mean_ci(values) if values else None


def main():
    ap = argparse.ArgumentParser()
    for k in ['root', 'panels', 'strategies', 'seeds', 'panel-seeds', 'sweep-alphas', 'sweep-betas', 'sweep-seeds',
              'chosen', 'out']:
        ap.add_argument('--' + k, default='')
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    # Seeds per panel: --panel-seeds "panel:1,2,3 ..." over the default --seeds.
    panel_seeds = {}
    for item in a.panel_seeds.split():
        panel, _, seeds = item.partition(':')
        panel_seeds[panel] = seeds.replace(',', ' ').split()
    summary = {'panels': {}, 'fig5': {}, 'fig5_ci': {}, 'fig6': {}, 'fig6_mean': {}, 'traces': []}
    if a.chosen and os.path.exists(a.chosen):
        summary['chosen'] = json.load(open(a.chosen))
    mean_curve_rows = []
    for panel in a.panels.split():
        summary['panels'][panel] = {}
        seeds_of_panel = panel_seeds.get(panel, a.seeds.split())
        panel_strategies = []
        for st in a.strategies.split():
            folder = f'{a.root}/runs/{panel}/{st}'
            seeds = [s for s in seeds_of_panel if os.path.exists(f'{folder}/seed{s}/curve.csv')]
            if not seeds:
                continue
            panel_strategies.append(st)
            curves = [read_csv(f'{folder}/seed{s}/curve.csv') for s in seeds]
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
            runs = []
            for s in seeds:
                path = f'{folder}/seed{s}/run.json'
                runs.append(json.load(open(path)) if os.path.exists(path) else {})
            start = mean_ci([float(c[0]['test_accuracy']) for c in curves])
            majority = mean_ci([r.get('majority_rate', float('nan')) for r in runs])
            # Theta (what the planner believes) beside the observations' accuracy on test objects,
            # weighted by how often the policy used each (attribute, behavior), at the last batch.
            theta = test = weight = 0.0
            for s in seeds:
                path = f'{folder}/seed{s}/observation_check.csv'
                if not os.path.exists(path): continue
                for r in read_csv(path):
                    if int(r['batch']) != nb - 1 or not r.get('test_accuracy'): continue
                    n = sum(int(r[k]) for k in ['test_tp', 'test_fp', 'test_fn', 'test_tn'])
                    theta += n * float(r['theta_accuracy']); test += n * float(r['test_accuracy']); weight += n
            check = {'theta_accuracy': theta / weight, 'test_accuracy': test / weight} if weight else None
            # Calibration of the last batch, pooled over seeds (the reliability diagram).
            tables = [read_csv(f'{folder}/seed{s}/calibration.csv') for s in seeds
                      if os.path.exists(f'{folder}/seed{s}/calibration.csv')]
            calibration = pooled_calibration(tables, nb - 1) if len(tables) == len(seeds) else []
            if calibration:
                with open(f'{a.out}/calib_{panel}_{st}.dat', 'w') as f:
                    f.write('# bin mean_belief accuracy count (last batch, pooled over seeds)\n')
                    for c in calibration:
                        f.write(f"{c['bin']} {c['mean_belief']:.6g} {c['accuracy']:.6g} {c['count']}\n")
            mean_curve_rows.extend((panel, st, r['hours'], r['accuracy']) for r in rows)
            summary['panels'][panel][st] = {
                'rows': rows, 'seeds': len(curves), 'start_ci': start, 'majority': majority,
                'observation_check': check,
                'final_cost_ci': mean_ci([float(c[nb - 1]['mean_test_cost_seconds']) for c in curves]),
                'final_ece': batch_field(runs, nb - 1, 'calibration_error'),
                'final_base_rate': batch_field(runs, nb - 1, 'base_rate_accuracy'),
                'final_answer_belief': batch_field(runs, nb - 1, 'mean_answer_belief'),
                'final_reliability': batch_field(runs, nb - 1, 'reliability'),
                'final_delta': batch_field(runs, nb - 1, 'delta'),
                'positive_reward_steps_last': batch_field(runs, nb - 1, 'mean_positive_reward_steps'),
                'positive_reward_steps_mean': batches_mean_field(runs, nb, 'mean_positive_reward_steps'),
                'calibration': calibration}
        # ITRS and ITRS (calibrated) against the baselines at equal training cost, once with the
        # retrained and once with the frozen Random Legal (those present).
        per = summary['panels'][panel]
        for st in ['itrs', 'itrs-calibrated']:
            if st not in per:
                continue
            per[st]['equal_cost'] = {}
            for random_legal in ['random-legal', 'random-legal-offline']:
                if random_legal not in per:
                    continue
                baselines = [b for b in [random_legal, 'repeated-assembly'] if b in per]
                above, compared = count_above_at_equal_cost(per[st]['rows'], [per[b]['rows'] for b in baselines])
                per[st]['equal_cost'][random_legal] = {'baselines': baselines, 'above': above, 'compared': compared,
                                                       'points': len(per[st]['rows'])}
        # Fig. 5: per-attribute accuracy at the first batch reaching 2 training hours (or the last).
        if panel.endswith('_n1') and panel_strategies:
            per = {}
            for st in panel_strategies:
                per[st] = {}
                for s in seeds_of_panel:
                    path = f'{a.root}/runs/{panel}/{st}/seed{s}/attribute_accuracy.csv'
                    if not os.path.exists(path): continue
                    rows = read_csv(path)
                    batches = sorted({int(r['batch']) for r in rows})
                    if not batches: continue
                    pick = next((b for b in batches if any(float(r['training_cost_hours']) >= 2 and int(r['batch']) == b for r in rows)), batches[-1])
                    for r in rows:
                        if int(r['batch']) == pick:
                            per[st].setdefault(r['attribute'], []).append(float(r['accuracy']))
            # Ranked by ITRS (or the first strategy present); a strategy without an attribute: nan.
            ranker = per.get('itrs') or per[panel_strategies[0]]
            attrs = sorted({x for st in per for x in per[st]}, key=lambda x: (-sum(ranker.get(x, [0])) / max(1, len(ranker.get(x, []))), x))
            mean = lambda v: sum(v) / len(v) if v else float('nan')
            with open(f'{a.out}/fig5_{panel}.dat', 'w') as f:
                f.write('# attribute ' + ' '.join(panel_strategies) + '\n')
                for attr in attrs:
                    f.write(attr + ' ' + ' '.join(f"{mean(per[st].get(attr, [])):.6g}" for st in panel_strategies) + '\n')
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
        seed = panel_seeds.get(n1[0], a.seeds.split())[:1]
        path = f'{a.root}/runs/{n1[0]}/itrs/seed{seed[0]}/trials.jsonl' if seed else ''
        trials = [json.loads(l) for l in open(path)][1:] if os.path.exists(path) else []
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
