#!/usr/bin/env python3
"""Writes report.md from a figures folder (summary.json + figures): the learning curves with
intervals, the calibration of every strategy (ECE, belief in the answer, fitted reliability,
reliability diagrams), positive-reward steps, per-attribute accuracies, the alpha x beta sweep
on validation objects and its choice, two traces, the paper's claims under each protocol variant,
and where the results agree or disagree with the paper's claims."""
import argparse, json, os

NAMES = {'random-legal': 'Random Legal', 'random-legal-offline': 'Random Legal (frozen)',
         'repeated-assembly': 'Repeated Assembly', 'itrs': 'ITRS', 'itrs-calibrated': 'ITRS (calibrated)'}
BASELINES = ['random-legal', 'repeated-assembly']


def ci(value, digits=3):
    """`m [lo, hi]` of a (mean, lo, hi) triple; empty when absent."""
    if not value:
        return ''
    return f'{value[0]:.{digits}f} [{value[1]:.{digits}f}, {value[2]:.{digits}f}]'


def panel_title(panel):
    dataset, _, rest = panel.partition('_')
    n, _, variant = rest.partition('_')
    return f"{panel} ({dataset}, N = {n[1:]}{', query pretraining' if variant == 'query' else ''})"


def final_ci(d):
    r = d['rows'][-1]
    return (r['accuracy'], r['lo'], r['hi'])


def variant_claims(panels):
    """The paper's claims (rows) under each protocol variant (columns): N = 1 and 2, all-attribute
    or query pretraining, retrained or frozen Random Legal, for the dataset that has the query
    variants (else the first). Each cell: the numbers with 95% intervals, then yes or no (by the
    means). Empty when no column has ITRS and a Random Legal."""
    names = list(panels)
    datasets = [p.split('_')[0] for p in names if p.endswith('_query')] or [p.split('_')[0] for p in names]
    if not datasets:
        return []
    d = datasets[0]
    columns = []
    for n in ['1', '2']:
        for suffix, pretraining in [('', 'all-attribute'), ('_query', 'query')]:
            per = panels.get(f'{d}_n{n}{suffix}')
            if not per or 'itrs' not in per:
                continue
            for rl, how in [('random-legal', 'retrained'), ('random-legal-offline', 'frozen')]:
                if rl in per:
                    columns.append((f'N={n}, {pretraining} pretraining, Random Legal {how}', per, rl))
    if not columns:
        return []
    def above(per, rl, st):
        e = per.get(st, {}).get('equal_cost', {}).get(rl)
        if not e:
            return 'n/a'
        yes = e['compared'] > 0 and e['above'] == e['compared']
        return f"{e['above']} of {e['compared']} points: {'yes' if yes else 'no'}"
    def weakest(per, rl):
        others = [o for o in ['repeated-assembly', 'itrs'] if o in per]
        if not others:
            return 'n/a'
        low = min(others, key=lambda o: final_ci(per[o])[0])
        yes = all(final_ci(per[rl])[0] < final_ci(per[o])[0] for o in others)
        return f"{ci(final_ci(per[rl]))} vs {NAMES[low]} {ci(final_ci(per[low]))}: {'yes' if yes else 'no'}"
    def cheaper(per, rl):
        if 'repeated-assembly' not in per or not per['itrs'].get('final_cost_ci'):
            return 'n/a'
        a, b = per['itrs']['final_cost_ci'], per['repeated-assembly'].get('final_cost_ci')
        if not b:
            return 'n/a'
        return f"{ci(a, 1)} vs {ci(b, 1)} s: {'yes' if a[0] < b[0] else 'no'}"
    def ordering(per, rl):
        if 'repeated-assembly' not in per:
            return 'n/a'
        m = [final_ci(per[o])[0] for o in ['itrs', 'repeated-assembly', rl]]
        return f"{m[0]:.3f} > {m[1]:.3f} > {m[2]:.3f}: {'yes' if m[0] > m[1] > m[2] else 'no'}"
    rows = [('ITRS above both baselines at equal training cost (every ITRS point within their cost ranges)',
             lambda per, rl: above(per, rl, 'itrs')),
            ('ITRS (calibrated) above both baselines at equal training cost (not a claim of the paper)',
             lambda per, rl: above(per, rl, 'itrs-calibrated')),
            ('Random Legal the weakest at the end (final accuracy, against the lowest other)', weakest),
            ("ITRS's mean test cost below Repeated Assembly's (last batch)", cheaper),
            ('Final accuracy ITRS > Repeated Assembly > Random Legal', ordering)]
    L = ['## Protocol variants against the paper\'s claims', '',
         f'{d}: each column a variant of the protocol (N; pretraining on every attribute of each pretraining',
         "object, or the paper's reading: only one drawn query's attributes; Random Legal retrained after",
         'every batch or with its perception frozen after pretraining, as the baseline). Baselines: that',
         'Random Legal and Repeated Assembly. Numbers: mean [95% t-interval over seeds]; yes/no compares the',
         'means (overlapping intervals are not a separation).', '',
         '| claim | ' + ' | '.join(c[0] for c in columns) + ' |', '|---' * (len(columns) + 1) + '|']
    for claim, cell in rows:
        L.append(f'| {claim} | ' + ' | '.join(cell(per, rl) for _, per, rl in columns) + ' |')
    return L + ['']


def run_code_versions(runs_root):
    """The code versions recorded in the runs' run.json, most frequent first."""
    counts = {}
    for folder, _, files in sorted(os.walk(runs_root)):
        if 'run.json' in files:
            try:
                version = json.load(open(os.path.join(folder, 'run.json')))['provenance']['code_version']
            except (OSError, ValueError, KeyError, TypeError):
                version = 'unknown'
            counts[version] = counts.get(version, 0) + 1
    return sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))


def run_warnings_section(runs_root, limit=20):
    """The warnings onral-experiment recorded in the runs' run.json (unconverged solves, accuracy
    not above the majority-class rate): a count per kind, then up to `limit` runs by folder."""
    found = []
    for folder, _, files in sorted(os.walk(runs_root)):
        if 'run.json' in files:
            try:
                warnings = json.load(open(os.path.join(folder, 'run.json'))).get('warnings', [])
            except (OSError, ValueError):
                continue
            found += [(os.path.relpath(folder, runs_root), w) for w in warnings]
    if not found:
        return []
    kinds = {}
    for _, w in found:
        kind = 'unconverged solves' if 'solves stopped' in w else 'final accuracy not above the majority-class rate'
        kinds[kind] = kinds.get(kind, 0) + 1
    L = ['## Warnings from the runs', '',
         'onral-experiment warns (stderr and run.json) when solves stop before their target gap and when',
         'the final test accuracy is not above the majority-class rate: ' +
         ', '.join(f'{k}: {n} runs' for k, n in sorted(kinds.items())) + '.', '']
    L += [f'- `{folder}`: {w}' for folder, w in found[:limit]]
    if len(found) > limit:
        L.append(f'- ... and {len(found) - limit} more (run.json of each run)')
    return L + ['']


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--figures', required=True)
    ap.add_argument('--out', required=True)
    ap.add_argument('--datasets-root', default='', help='OUT_DIR: its <dataset>/learn_changes.txt are shown')
    ap.add_argument('--datasets', default='', help='space-separated dataset names')
    a = ap.parse_args()
    s = json.load(open(os.path.join(a.figures, 'summary.json')))
    rel = os.path.relpath(a.figures, os.path.dirname(os.path.abspath(a.out)))
    runs_root = os.path.join(os.path.dirname(os.path.abspath(a.figures)), 'runs')
    versions = run_code_versions(runs_root)
    if not versions:
        code = 'no run recorded a code version'
    elif len(versions) == 1:
        code = f'runs of code {versions[0][0]}'
    else:
        code = 'runs of code ' + ', '.join(f'{v} ({n} runs)' for v, n in versions)
    L = ['# On-RAL experiments: ITRS against Random Legal and Repeated Assembly', '',
         f'Generated by `make experiments` (pipelines/report.py) from {code}. Every run folder holds its',
         'config and code version in curve.csv, trials.jsonl and run.json. Intervals: 95% t-intervals over seeds.', '']
    claims = []
    fits = {}
    fits_path = os.path.join(a.figures, 'fits.csv')
    if os.path.exists(fits_path):
        lines = [l.strip().split(',') for l in open(fits_path) if l.strip()]
        for row in lines[1:]:
            fits[(row[0], row[1])] = dict(zip(lines[0], row))
    L += ['## Learning curves (Fig. 4)', '',
          'Accuracy on 1000 test trials (testing objects, no learning) after pretraining (start) and after',
          'the last training batch (final); the majority-class rate is the accuracy of always answering the',
          "most frequent value of each queried attribute among the same test trials (read from the test objects'",
          "own labels); the robot's majority answers the most frequent value among the robot's labeled objects",
          "at the last batch, on the same test trials (what a robot without perception could do). Fit: Ceres least squares",
          'of the mean curve to acc(h) = a - (a - a0) exp(-h / tau) (onral-curve-fit): a is the fitted',
          'asymptote, h95 the training hours where the fit reaches 95% of a (0: already at the start), RMS',
          'the residual.', '']
    chosen = s.get('chosen')
    L += [(f"ITRS and ITRS (calibrated) use alpha = {chosen['alpha']}, beta = {chosen['beta']}, chosen by the sweep on "
           "validation objects (below)." if chosen else
           "No sweep ran (it needs CY101): ITRS and ITRS (calibrated) use their configs' alpha and beta."), '']
    for panel, per in s['panels'].items():
        L += [f'### {panel_title(panel)}', '', f'![{panel}]({rel}/fig4_{panel}.png)', '',
              '| strategy | seeds | start [95% CI] | final [95% CI] | final ECE [95% CI] | majority rate | robot\'s majority '
              '| training hours | mean test cost (s) | fit a | fit h95 (h) | fit tau (h) | fit RMS |',
              '|---|---|---|---|---|---|---|---|---|---|---|---|---|']
        for st, d in per.items():
            r0, rl = d['rows'][0], d['rows'][-1]
            s0 = d.get('start_ci', [r0['accuracy']] * 3)
            m = d.get('majority', [float('nan')] * 3)
            f = fits.get((panel, st))
            fit = (f"| {float(f['asymptote']):.3f} | {float(f['hours_to_95']):.2f} | {float(f['tau_hours']):.2f} "
                   f"| {float(f['rms']):.4f} |") if f else '| | | | |'
            L.append(f"| {NAMES.get(st, st)} | {d['seeds']} | {s0[0]:.3f} [{s0[1]:.3f}, {s0[2]:.3f}] | {rl['accuracy']:.3f} "
                     f"[{rl['lo']:.3f}, {rl['hi']:.3f}] | {ci(d.get('final_ece'))} | {m[0]:.3f} "
                     f"| {ci(d.get('final_base_rate'))} | {rl['hours']:.2f} "
                     f"| {rl['cost']:.1f} " + fit)
        L.append('')
        checks = [(st, d['observation_check']) for st, d in per.items() if d.get('observation_check')]
        if checks:
            L += ['Theta against the test objects at the last batch (observations of the actions the policy took;',
                  'accuracy = P(z = y), weighted by use): ' + '; '.join(
                      f"{NAMES.get(st, st)} Theta {c['theta_accuracy']:.3f}, test {c['test_accuracy']:.3f}"
                      for st, c in checks) + '.', '']
        baselines = [o for o in BASELINES if o in per]
        if 'itrs' in per and baselines:
            it = per['itrs']['rows']
            nb = min(len(per[o]['rows']) for o in baselines + ['itrs'])
            above = [b for b in range(nb) if all(it[b]['accuracy'] > per[o]['rows'][b]['accuracy'] for o in baselines)]
            sig = [b for b in range(nb) if all(it[b]['lo'] > per[o]['rows'][b]['hi'] for o in baselines)]
            # At equal training cost (aggregate.py: ITRS's points against the baselines' mean curves
            # interpolated at the same cumulative cost).
            e = per['itrs'].get('equal_cost', {}).get('random-legal', {'above': 0, 'compared': 0})
            claims.append(f"- {panel}: ITRS above both baselines along the whole curve (paper: yes): "
                          f"**{'yes' if len(above) == nb and e['above'] == e['compared'] else 'no'}**; at equal training cost "
                          f"(the paper's x-axis) mean above both at {e['above']} of {e['compared']} ITRS points within the "
                          f"baselines' cost ranges; by batch above both at {len(above)} of {nb} batches, "
                          f"intervals separated at {len(sig)}. Final: " +
                          ', '.join(f"{NAMES.get(o, o)} {ci(final_ci(per[o]))}" for o in per))
            for o in per:
                r = per[o]['rows']
                m = per[o].get('majority', [float('nan')])[0]
                claims.append(f"  - {NAMES.get(o, o)}: ends {'above' if r[-1]['accuracy'] > r[0]['accuracy'] else 'NOT above'} "
                              f"where it started ({r[0]['accuracy']:.3f} -> {r[-1]['accuracy']:.3f}); "
                              f"{'above' if r[-1]['accuracy'] > m else 'NOT above'} the majority-class rate {m:.3f}")
    calibration = [(panel, per) for panel, per in s['panels'].items() if any(d.get('final_ece') for d in per.values())]
    if calibration:
        L += ['## Calibration', '',
              'How far the belief in the reported answer is from the fraction of right answers, on the test',
              'trials of the last batch: ECE = sum over the 10 belief bins of (bin count / trials) x |mean belief -',
              'accuracy| (calibration.csv of each run); the mean belief in the answer beside the accuracy; the',
              'reliability ITRS (calibrated) fitted on its labeled training trials (1: Theta as estimated).',
              'Diagram: the bins of the last batch pooled over seeds; on the diagonal a belief is calibrated.', '']
        for panel, per in calibration:
            L += [f'### {panel_title(panel)}', '', f'![calibration {panel}]({rel}/calib_{panel}.png)', '',
                  '| strategy | final ECE [95% CI] | mean belief in the answer | accuracy | fitted reliability |',
                  '|---|---|---|---|---|']
            for st, d in per.items():
                L.append(f"| {NAMES.get(st, st)} | {ci(d.get('final_ece'))} | {ci(d.get('final_answer_belief'))} "
                         f"| {ci(final_ci(d))} | {ci(d.get('final_reliability'))} |")
            L.append('')
    loops = [(panel, st, d) for panel, per in s['panels'].items() for st, d in per.items()
             if d.get('positive_reward_steps_last')]
    if loops:
        L += ['## Positive-reward loop', '',
              "The paper's shaped reward admits a loop when alpha * Ent exceeds an action's cost plus beta * IE:",
              'an action with a positive reward, repeatable, is worth taking for its own sake. Actions taken with a',
              'shaped reward > 0 per test trial, last batch and mean over batches [95% CI over seeds]:', '']
        for panel in dict.fromkeys(p for p, _, _ in loops):
            L.append(f'- {panel}: ' + '; '.join(
                f"{NAMES.get(st, st)} {ci(d['positive_reward_steps_last'], 2)}, mean {ci(d.get('positive_reward_steps_mean'), 2)}"
                for p, st, d in loops if p == panel))
        L.append('')
    if s['fig5']:
        L += ['## Per-attribute accuracy at a 2-hour training budget (Fig. 5)', '']
        for panel, per in s['fig5'].items():
            L += [f'![fig5]({rel}/fig5_{panel}.png)', '']
            ranker = per.get('itrs') or next(iter(per.values()), {})
            attrs = sorted(ranker.keys(), key=lambda x: -ranker[x])
            L += ['| attribute | ' + ' | '.join(NAMES.get(st, st) for st in per) + ' |', '|---' * (len(per) + 1) + '|']
            best = 0
            for x in attrs:
                L.append(f'| {x} | ' + ' | '.join(f'{per[st].get(x, float("nan")):.3f}' for st in per) + ' |')
                if all(ranker[x] >= per[st].get(x, 0) for st in per): best += 1
            L.append('')
            claims.append(f'- {panel}: ITRS best (or tied) on {best} of {len(attrs)} attributes at 2 training hours '
                          f'(paper: 7 of 10; our attributes are the 10 most learnable of our features, not the paper\'s).')
            for x in ['plastic', 'hard', 'empty']:
                if per and all(x in per[st] for st in per):
                    top = max(per[st][x] for st in per)
                    claims.append(f"  - {x}: best strategy {top:.3f} ({'at most' if top <= 0.8 else 'ABOVE'} 80%; paper: "
                                  f"at most 80% for all three)")
                else:
                    claims.append(f"  - {x}: not among our selected attributes: the paper's 'at most 80%' cannot be checked")
            hard = [x for x in attrs if max(per[st].get(x, 0) for st in per) <= 0.8]
            claims.append(f"  - our attributes at most 80% for every strategy: {', '.join(hard) if hard else 'none'}")
    if s['fig6']:
        L += ['## alpha x beta sweep of ITRS on CY101, N = 1 (Fig. 6)', '',
              'The sweep ran on validation objects (a seeded third of the training objects; the test objects are',
              'never evaluated): its accuracies are validation accuracies, and the panels\' alpha and beta are',
              'chosen from them (pipelines/choose_alpha_beta.py, sweep/chosen.json).', '']
        chosen = s.get('chosen')
        if chosen:
            L += [f"Chosen: **alpha = {chosen['alpha']}, beta = {chosen['beta']}** (mean validation accuracy "
                  f"{chosen['mean_accuracy']:.3f}; criterion: {chosen['criterion']}). The panels' ITRS and "
                  f"ITRS (calibrated) runs use them (`{chosen['make_args']}`).", '']
        for phase, grid in s['fig6'].items():
            L += [f'![{phase}]({rel}/fig6_{phase}.png)', '', f'{phase}: ' +
                  ', '.join(f'{k} {v:.3f}' for k, v in sorted(grid.items(), key=lambda kv: -kv[1])), '']
        if s.get('fig6_mean'):
            L += ['Mean validation accuracy over all batches and seeds per cell [95% CI over seeds], best first:', '',
                  '| alpha, beta | mean validation accuracy |', '|---|---|']
            for k, v in sorted(s['fig6_mean'].items(), key=lambda kv: -kv[1][0]):
                L.append(f'| {k} | {v[0]:.3f} [{v[1]:.3f}, {v[2]:.3f}] |')
            L.append('')
    if s['traces']:
        L += ['## Two training trials of the same query (Tables II and III)', '']
        for t in s['traces']:
            L += [f"Batch {t['batch'] + 1}, object `{t['object']}`, query {t['query']}, truth {t['truth']}, "
                  f"answer {t['answer']} ({'right' if t['correct'] else 'wrong'}), cost {t['cost']:.1f} s", '',
                  '| step | action | observation | belief over y before the action |', '|---|---|---|---|']
            for i, act in enumerate(t['actions']):
                obs = t['observations'][i] if i < len(t['observations']) else ''
                L.append(f"| {i} | {act} | {obs} | {' '.join(f'{p:.3f}' for p in t['beliefs'][i])} |")
            L.append('')
    L += variant_claims(s['panels'])
    L += ['## Agreement with the paper', ''] + claims + ['']
    L += run_warnings_section(runs_root)
    changes = []
    for d in a.datasets.split():
        path = os.path.join(a.datasets_root, d, 'learn_changes.txt')
        if a.datasets_root and os.path.exists(path):
            changes += [f'### {d}', '', '```'] + open(path).read().rstrip('\n').split('\n') + ['```', '']
    if changes:
        L += ['## What the last learn step changed', '',
              'From each dataset\'s learn_changes.txt (onral-learn): behaviors recomputed or reused from',
              'learn_cache/, and the new trials per behavior.', ''] + changes
    # Written under a temporary name and renamed: an interrupted run leaves no half report.
    tmp = a.out + '.tmp'
    open(tmp, 'w').write('\n'.join(L) + '\n')
    os.replace(tmp, a.out)

if __name__ == '__main__':
    main()
