# Copyright 2026 The pointing_teach authors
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

"""Every dependency of package.xml is a key that rosdep resolves for Jazzy on Ubuntu noble."""

import importlib.util
import pathlib
import re
import xml.etree.ElementTree as ElementTree

ROOT = pathlib.Path(__file__).resolve().parents[1]
KEYS = ROOT / 'test' / 'rosdep' / 'jazzy_noble_keys.txt'
DEPEND_TAGS = ('depend', 'build_depend', 'build_export_depend', 'buildtool_depend',
               'buildtool_export_depend', 'exec_depend', 'test_depend', 'doc_depend')


def _list_keys():
    spec = importlib.util.spec_from_file_location('list_keys', KEYS.with_name('list_keys.py'))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _resolvable_keys():
    lines = KEYS.read_text().splitlines()
    return [line for line in lines if not line.startswith('#')], lines[:3]


def test_every_dependency_of_package_xml_is_a_jazzy_noble_rosdep_key():
    keys, _ = _resolvable_keys()
    package = ElementTree.parse(ROOT / 'package.xml').getroot()
    depends = [(element.tag, element.text.strip()) for tag in DEPEND_TAGS
               for element in package.iter(tag)]
    assert len(depends) > 10
    unknown = ['<%s>%s' % depend for depend in depends if depend[1] not in set(keys)]
    assert not unknown, ('not rosdep keys for Jazzy on Ubuntu noble (%s): %s'
                         % (KEYS.relative_to(ROOT), ', '.join(unknown)))


def test_the_key_list_is_whole_sorted_and_names_its_source():
    keys, header = _resolvable_keys()
    assert header[0].endswith('(%d), one per line.' % len(keys))
    assert re.search(r'ros/rosdistro commit [0-9a-f]{40} \(\d{4}-\d\d-\d\d\), files '
                     r'rosdep/base.yaml, rosdep/python.yaml and jazzy/distribution.yaml',
                     header[1]), header[1]
    assert re.search(r'Listed on \d{4}-\d\d-\d\d by: python3 test/rosdep/list_keys.py',
                     header[2]), header[2]
    assert keys == sorted(set(keys))
    assert {'rclpy', 'launch_ros', 'python3-numpy', 'fonts-noto', 'pydocstyle'} <= set(keys)


def test_rules_resolve_as_rosdep_resolves_them_for_noble():
    resolves = _list_keys().resolves
    assert resolves({'debian': ['a'], 'ubuntu': ['a']})
    assert resolves({'ubuntu': {'noble': ['a'], 'jammy': None}})
    assert resolves({'ubuntu': {'*': ['a'], 'focal': None}})
    assert resolves({'ubuntu': {'pip': {'packages': ['a']}}})
    assert resolves({'ubuntu': {'noble': {'apt': {'packages': ['a']}}}})
    assert resolves({'*': {'pip': {'packages': ['a']}}})
    assert resolves({'ubuntu': []})  # resolves to nothing to install
    assert not resolves({'debian': ['a'], 'fedora': ['a']})
    assert not resolves({'ubuntu': {'jammy': ['a']}})
    assert not resolves({'ubuntu': {'noble': None, '*': ['a']}})
    assert not resolves({'ubuntu': {'*': None, 'jammy': ['a']}})
    assert not resolves({'ubuntu': None})
    assert not resolves({'ubuntu': {'noble': {'apt': None}}})


def test_released_packages_of_the_distribution_file():
    released = _list_keys().released_packages
    distribution = {'release_platforms': {'ubuntu': ['noble']}, 'repositories': {
        'one': {'release': {'version': '1.0.0-1'}},
        'many': {'release': {'packages': ['many_msgs', 'many_ros'], 'version': '2.0.0-1'}},
        'unreleased': {'source': {'type': 'git'}}}}
    assert sorted(released(distribution)) == ['many_msgs', 'many_ros', 'one']
    distribution['release_platforms'] = {'ubuntu': ['jammy']}
    assert released(distribution) == []
