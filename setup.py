# Copyright 2026 The desk_ros authors
# SPDX-License-Identifier: Apache-2.0
from glob import glob
import os

from setuptools import Extension, find_packages, setup

PACKAGE = 'desk_ros'


def tree(folder):
    """data_files entries installing every file below ``folder`` under share/."""
    entries = {}
    for path in sorted(glob(folder + '/**/*', recursive=True)):
        if os.path.isfile(path):
            entries.setdefault(os.path.join('share', PACKAGE, os.path.dirname(path)), []).append(
                path
            )
    return sorted(entries.items())


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['tests', 'tests.*']),
    # the per-frame arithmetic (desk_ros/core/compiled.py): the windows' interpolation and
    # calibration, the task decoder's filter; no fused multiply-add
    ext_modules=[
        Extension(
            f'desk_ros.core.{name}',
            [f'desk_ros/core/{name}.c'],
            depends=['desk_ros/core/_buffers.h'],
            extra_compile_args=['-O2', '-ffp-contract=off'],
        )
        for name in ('_windows', '_task_filter')
    ],
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        (
            'share/' + PACKAGE + '/models',
            glob('models/*.json') + glob('models/*.onnx.gz') + glob('models/*.md'),
        ),
        ('share/' + PACKAGE + '/config', glob('config/*.yaml')),
        ('share/' + PACKAGE + '/launch', glob('launch/*.py')),
    ]
    + tree('bags'),
    # numpy, scipy, scikit-learn, joblib and rosbags come from rosdep on a
    # ROS install and from requirements.txt in the project's own venv.
    install_requires=['setuptools'],
    zip_safe=False,
    maintainer='desk_ros developers',
    maintainer_email='desk-ros@example.com',
    description='Online surgeme recognition from robot kinematics (DESK peg transfer).',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'train = desk_ros.train:main',
            'generate = desk_ros.generate:main',
            'convert = desk_ros.convert:main',
            'recognizer = desk_ros.recognizer:main',
            'evaluate = desk_ros.evaluate:main',
            'annotate = desk_ros.annotate:main',
            'pipeline = desk_ros.pipeline:main',
        ],
    },
)
