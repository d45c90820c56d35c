#!/usr/bin/env python3
"""Tests of the pipeline's Python steps on hand-made inputs: the choice of alpha and beta from a
sweep folder (pipelines/choose_alpha_beta.py) and, from pipelines/aggregate.py, the count of
points above both baselines at equal training cost and the pooled reliability diagram.
Usage: pipeline_scripts_test.py SOURCE_DIR (run by ctest as pipeline_scripts_test)."""
import json, os, subprocess, sys, tempfile, unittest

PIPELINES = os.path.join(sys.argv.pop(1) if len(sys.argv) > 1 else '.', 'pipelines')
sys.path.insert(0, PIPELINES)
import aggregate  # noqa: E402
import choose_alpha_beta  # noqa: E402


def read(path):
    with open(path) as f:
        return f.read()


def write_curve(folder, accuracies):
    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, 'curve.csv'), 'w') as f:
        f.write('# {"provenance": {}}\nbatch,training_cost_hours,test_accuracy,mean_test_cost_seconds\n')
        for b, acc in enumerate(accuracies):
            f.write(f'{b},{0.5 * b},{acc},20\n')


def choose(sweep, alphas, betas, seeds):
    out, args = os.path.join(sweep, 'chosen.json'), os.path.join(sweep, 'chosen_args.txt')
    subprocess.run([sys.executable, os.path.join(PIPELINES, 'choose_alpha_beta.py'), '--sweep', sweep,
                    '--alphas', alphas, '--betas', betas, '--seeds', seeds, '--out', out, '--args', args], check=True)
    return json.loads(read(out)), read(args)


class ChooseAlphaBetaTest(unittest.TestCase):
    def test_highest_mean_over_batches_and_seeds(self):
        with tempfile.TemporaryDirectory() as sweep:
            # a1_b10 has the best last batch but a2_b0 the best mean over batches and seeds
            # (0.80 against 0.775, 0.7 and 0.75).
            write_curve(f'{sweep}/a1_b0/seed1', [0.70, 0.70]); write_curve(f'{sweep}/a1_b0/seed2', [0.70, 0.70])
            write_curve(f'{sweep}/a1_b10/seed1', [0.60, 0.95]); write_curve(f'{sweep}/a1_b10/seed2', [0.60, 0.95])
            write_curve(f'{sweep}/a2_b0/seed1', [0.90, 0.90]); write_curve(f'{sweep}/a2_b0/seed2', [0.70, 0.70])
            write_curve(f'{sweep}/a2_b10/seed1', [0.75, 0.75]); write_curve(f'{sweep}/a2_b10/seed2', [0.75, 0.75])
            chosen, args = choose(sweep, '1 2', '0 10', '1 2')
            self.assertEqual((chosen['alpha'], chosen['beta']), (2, 0))
            self.assertAlmostEqual(chosen['mean_accuracy'], 0.80)
            self.assertEqual(args, '--set alpha=2 --set beta=0\n')
            self.assertEqual(chosen['make_args'], '--set alpha=2 --set beta=0')
            cells = {(c['alpha'], c['beta']): c['mean_accuracy'] for c in chosen['cells']}
            self.assertEqual(len(cells), 4)
            self.assertAlmostEqual(cells[(1, 10)], 0.775)

    def test_ties_go_to_the_smaller_alpha_then_beta(self):
        with tempfile.TemporaryDirectory() as sweep:
            # Three cells tie at 0.8 (to 9 decimals); given in an order that is not sorted, and
            # the values 10 and 4 sort the other way as text.
            write_curve(f'{sweep}/a10_b0/seed1', [0.8, 0.8])
            write_curve(f'{sweep}/a4_b40/seed1', [0.7, 0.9])
            write_curve(f'{sweep}/a4_b160/seed1', [0.8, 0.8])
            write_curve(f'{sweep}/a10_b40/seed1', [0.5, 0.5])
            write_curve(f'{sweep}/a4_b0/seed1', [0.5, 0.5])
            write_curve(f'{sweep}/a10_b160/seed1', [0.5, 0.5])
            chosen, _ = choose(sweep, '10 4', '160 40 0', '1')
            self.assertEqual((chosen['alpha'], chosen['beta']), (4, 40))

    def test_args_kept_when_the_choice_is_the_same(self):
        with tempfile.TemporaryDirectory() as sweep:
            write_curve(f'{sweep}/a1_b40/seed1', [0.9]); write_curve(f'{sweep}/a4_b40/seed1', [0.8])
            choose(sweep, '1 4', '40', '1')
            args = os.path.join(sweep, 'chosen_args.txt')
            os.utime(args, (1, 1))
            choose(sweep, '1 4', '40', '1')
            self.assertEqual(os.stat(args).st_mtime, 1)  # same choice: not rewritten
            write_curve(f'{sweep}/a4_b40/seed1', [0.95])
            chosen, text = choose(sweep, '1 4', '40', '1')
            self.assertEqual(text, '--set alpha=4 --set beta=40\n')
            self.assertNotEqual(os.stat(args).st_mtime, 1)

    def test_args_refreshed_from_chosen_json(self):
        with tempfile.TemporaryDirectory() as sweep:
            path = os.path.join(sweep, 'chosen.json')
            with open(path, 'w') as f:
                json.dump({'alpha': 8, 'beta': 640}, f)
            args = os.path.join(sweep, 'args.txt')
            subprocess.run([sys.executable, os.path.join(PIPELINES, 'choose_alpha_beta.py'), '--args-from', path,
                            '--args', args], check=True)
            self.assertEqual(read(args), '--set alpha=8 --set beta=640\n')


def curve(points):
    return [{'hours': h, 'accuracy': a} for h, a in points]


class EqualCostTest(unittest.TestCase):
    def test_count_against_interpolated_baselines(self):
        baseline_a = curve([(0, 0.5), (2, 0.7), (4, 0.9)])     # at 1 h: 0.6, at 3 h: 0.8
        baseline_b = curve([(0, 0.6), (3, 0.6)])               # flat 0.6 up to 3 h
        itrs = curve([(0, 0.65), (1, 0.61), (3, 0.79), (5, 0.99)])
        # 0 h: above both (0.65 > 0.5, 0.6); 1 h: above 0.6 and 0.6; 3 h: 0.79 < 0.8;
        # 5 h: beyond both baselines' costs, not compared.
        self.assertEqual(aggregate.count_above_at_equal_cost(itrs, [baseline_a, baseline_b]), (2, 3))
        # Against one baseline only, 3 h is within range and below; 5 h beyond.
        self.assertEqual(aggregate.count_above_at_equal_cost(itrs, [baseline_a]), (2, 3))
        # Equal is not above.
        self.assertEqual(aggregate.count_above_at_equal_cost(curve([(2, 0.7)]), [baseline_a]), (0, 1))
        self.assertEqual(aggregate.count_above_at_equal_cost(itrs, []), (0, 0))


class PooledCalibrationTest(unittest.TestCase):
    def test_count_weighted_over_seeds_of_one_batch(self):
        row = lambda batch, b, belief, acc, n: {'batch': str(batch), 'bin': str(b), 'mean_belief': str(belief),
                                                'accuracy': str(acc), 'count': str(n)}
        seed1 = [row(0, 9, 0.99, 0.1, 500), row(2, 9, 0.95, 0.8, 30), row(2, 5, 0.55, 0.5, 10)]
        seed2 = [row(2, 9, 0.97, 0.9, 10)]
        bins = aggregate.pooled_calibration([seed1, seed2], 2)
        self.assertEqual([b['bin'] for b in bins], [5, 9])
        self.assertEqual(bins[1]['count'], 40)
        self.assertAlmostEqual(bins[1]['mean_belief'], (30 * 0.95 + 10 * 0.97) / 40)
        self.assertAlmostEqual(bins[1]['accuracy'], (30 * 0.8 + 10 * 0.9) / 40)
        self.assertAlmostEqual(bins[0]['accuracy'], 0.5)


if __name__ == '__main__':
    unittest.main()
