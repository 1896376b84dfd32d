"""The noise's effect on G and H: a thesis experiment beside its noisy variant (config/noisy/).

    python examples/noisy_thesis.py [--out docs/figures]

Runs both with the sampled core (what the node graph computes, sample by sample), draws the
varying elements of G and H of each (``<out>/noisy_<scenario>.png``) and prints the drift of
the plain adaptive law under noise: how far each varying element moves over the second half
of the run (after convergence), noisy against noise-free, in the element's units, and
the rms and final deviation of the noisy element from the noise-free one.
"""

import argparse
import pathlib
import sys

import matplotlib
import numpy as np

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402

from ebf_identifier.core.config import element_index  # noqa: E402
from ebf_identifier.core.simulate import run_sampled  # noqa: E402
from ebf_identifier.io.scenario_file import config_dir  # noqa: E402
from ebf_identifier.io.scenario_file import load_scenario  # noqa: E402

SCENARIOS = ('spring_stiffness_step', 'ebf_sinusoid')


def element(history, name):
    which, r, c = element_index(name, history.G.shape[1], history.H.shape[2])
    return (history.G if which == 'G' else history.H)[:, r, c]


def drift(t, v):
    """Change of v over the second half of the run, and its slope (least squares), per s."""
    half = t >= t[-1] / 2
    slope = np.polyfit(t[half], v[half], 1)[0]
    return float(v[-1] - v[half][0]), float(slope)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', default='docs/figures')
    args = parser.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in SCENARIOS:
        clean = load_scenario(name)
        noisy = load_scenario(config_dir() / 'noisy' / f'{name}_noisy.yaml')
        runs = {'noise-free': run_sampled(clean), 'noisy': run_sampled(noisy)}
        names = clean.identifier.varying()
        fig, axes = plt.subplots(len(names), 1, figsize=(7, 1.8 * len(names)), sharex=True,
                                 squeeze=False)
        print(f'{name}: drift of the plain law over the second half (change, slope per s)')
        for ax, el in zip(axes[:, 0], names):
            row = [el]
            for label, h in runs.items():
                v = element(h, el)
                ax.plot(h.t, v, label=label, lw=0.8)
                change, slope = drift(h.t, v)
                row.append(f'{label}: {change:+.3e} ({slope:+.2e}/s)')
            ax.set_ylabel(el)
            h0, h1 = runs['noise-free'], runs['noisy']
            dev = element(h1, el) - element(h0, el)[h1.index]   # same samples (drops aside)
            row.append(f'rms(noisy - noise-free) {np.sqrt(np.mean(dev ** 2)):.3e}, '
                       f'last {dev[-1]:+.3e}')
            print('  ' + '   '.join(row))
        axes[0, 0].legend(loc='best', fontsize=8)
        axes[-1, 0].set_xlabel('t, s')
        fig.suptitle(f'{name}: G, H noise-free and through the sensors of {name}_noisy',
                     fontsize=9)
        fig.tight_layout()
        path = out / f'noisy_{name}.png'
        fig.savefig(path, dpi=110)
        plt.close(fig)
        print(f'  figure: {path}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
