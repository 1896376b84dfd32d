"""How far sampled identification (what the node runs) is from joint integration (the thesis).

For every shipped scenario: max |G_sampled - G_joint|, |H ...|, |e ...| per run, and the
identifier's own error for scale. Run: ``tools/env.sh python bench/sampled_vs_joint.py``.
"""

import numpy as np

from ebf_identifier.io.scenario_file import list_scenarios
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.core.simulate import run_joint
from ebf_identifier.core.simulate import run_sampled


def main():
    print('| scenario | identifier integrator | max abs dG | max abs dH | max abs de | '
          'max abs e (sampled) |')
    print('|---|---|---|---|---|---|')
    for name in list_scenarios():
        sc = load_scenario(name)
        s, j = run_sampled(sc), run_joint(sc)
        print(f'| {name} | {sc.identifier.integrator} | {np.abs(s.G - j.G).max():.1e} | '
              f'{np.abs(s.H - j.H).max():.1e} | {np.abs(s.e - j.e).max():.1e} | '
              f'{np.abs(s.e).max():.1e} |')


if __name__ == '__main__':
    main()
