# Copyright 2026 ved_bridge_sim developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

from glob import glob
import os

from setuptools import find_packages, setup

package_name = 'ved_bridge_sim'

setup(
    name=package_name,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        (os.path.join('share', package_name, 'launch'), glob('launch/*.launch.py')),
        (os.path.join('share', package_name, 'config'),
         glob('config/*.yaml') + glob('config/*.json') + glob('config/*.csv')),
        # example folders (an FE export: its YAML and its CSV side by side)
        *((os.path.join('share', package_name, folder),
           glob(os.path.join(folder, '*.yaml')) + glob(os.path.join(folder, '*.csv')))
          for folder in sorted(f.rstrip('/') for f in glob('config/*/'))),
    ],
    package_data={package_name: ['data/*', 'data/trains/*']},
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='ved_bridge_sim developers',
    maintainer_email='ved-bridge-sim@example.org',
    description='Railway bridges with viscoelastic dampers: physics, ROS 2 nodes, MCAP.',
    license='Apache-2.0',
    extras_require={'test': ['pytest']},
    entry_points={
        'console_scripts': [
            'ved-bridge = ved_bridge_sim.cli:main',
            'train_publisher = ved_bridge_sim.nodes.train_publisher:main',
            'bridge_simulator = ved_bridge_sim.nodes.bridge_simulator:main',
            'compliance_monitor = ved_bridge_sim.nodes.compliance_monitor:main',
            'ved_bridge_graph = ved_bridge_sim.nodes.graph:main',
            'mcap_recorder = ved_bridge_sim.nodes.mcap_recorder:main',
            'mcap_player = ved_bridge_sim.nodes.mcap_player:main',
            'foxglove_server = ved_bridge_sim.nodes.foxglove_server:main',
            'twin = ved_bridge_sim.nodes.twin_node:main',
            'sensor_emulator = ved_bridge_sim.nodes.sensor_emulator:main',
        ],
    },
)
