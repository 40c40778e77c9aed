"""The environment defaults of ``blockroots_ros.ros_env`` (no ROS needed)."""

import os

import pytest

from blockroots_ros.ros_env import ensure_local_ros_env

VARIABLES = ('OPENBLAS_NUM_THREADS', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'ROS_DOMAIN_ID',
             'FASTDDS_DEFAULT_PROFILES_FILE')


@pytest.fixture
def clean_environment(monkeypatch):
    for name in VARIABLES:
        monkeypatch.delenv(name, raising=False)
    return monkeypatch


def test_unset_variables_get_the_local_defaults(clean_environment):
    ensure_local_ros_env()
    assert os.environ['OPENBLAS_NUM_THREADS'] == '1'
    assert os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] == 'LOCALHOST'
    assert 10 <= int(os.environ['ROS_DOMAIN_ID']) <= 99
    assert os.environ['FASTDDS_DEFAULT_PROFILES_FILE'].endswith('fastdds_localhost.xml')
    assert os.path.isfile(os.environ['FASTDDS_DEFAULT_PROFILES_FILE'])


@pytest.mark.parametrize('name, value', [('OPENBLAS_NUM_THREADS', '4'),
                                         ('ROS_AUTOMATIC_DISCOVERY_RANGE', 'SUBNET'),
                                         ('ROS_DOMAIN_ID', '42'),
                                         ('FASTDDS_DEFAULT_PROFILES_FILE', '/etc/mine.xml')])
def test_what_the_user_set_is_kept(clean_environment, name, value):
    clean_environment.setenv(name, value)
    ensure_local_ros_env()
    assert os.environ[name] == value
