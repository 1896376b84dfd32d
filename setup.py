"""ament_python package ebf_identifier: nodes, numpy core and the CLI."""

from glob import glob

from setuptools import find_packages
from setuptools import setup

package_name = 'ebf_identifier'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(include=[package_name, package_name + '.*']),
    package_data={package_name: ['data/*.json']},
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', sorted(glob('config/*.yaml'))),
        ('share/' + package_name + '/config/fastdds', sorted(glob('config/fastdds/*.xml'))),
        ('share/' + package_name + '/config/claims', sorted(glob('config/claims/*.yaml'))),
        ('share/' + package_name + '/config/foxglove', sorted(glob('config/foxglove/*.json'))),
        ('share/' + package_name + '/config/noisy', sorted(glob('config/noisy/*.yaml'))),
    ],
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='ebf_identifier maintainers',
    maintainer_email='ebf-identifier-maintainers@example.org',
    description='Online identification of nonlinear dynamics (Narendra Lyapunov scheme).',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'plant_simulator = ebf_identifier.nodes.plant_simulator:main',
            'identifier = ebf_identifier.nodes.identifier:main',
            'recorder = ebf_identifier.nodes.recorder:main',
            'replayer = ebf_identifier.nodes.replayer:main',
            'foxglove_bridge = ebf_identifier.nodes.foxglove_bridge:main',
            'topic_adapter = ebf_identifier.nodes.topic_adapter:main',
            'ebf_identifier = ebf_identifier.cli:main',
        ],
    },
)
