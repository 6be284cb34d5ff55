from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'hexapod_hormone'

setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/urdf', glob('urdf/*.urdf')),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/launch', glob('launch/*.launch.py')),
        ('share/' + PACKAGE + '/scripts', glob('scripts/*.sh')),
    ],
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='hexapod_hormone maintainers',
    maintainer_email='maintainers@hexapod-hormone.dev',
    description='Per-leg CPGs coordinated by an improved artificial hormone mechanism (iAHM).',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'sim_node = hexapod_hormone.nodes.console:sim_node',
            'cpg_node = hexapod_hormone.nodes.console:cpg_node',
            'hormone_node = hexapod_hormone.nodes.console:hormone_node',
            'damage_injector = hexapod_hormone.nodes.console:damage_injector',
            'recorder = hexapod_hormone.nodes.console:recorder',
            'experiments = hexapod_hormone.experiments.cli:main',
        ],
    },
)
