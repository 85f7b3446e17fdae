# Copyright 2026 ship_los_mpc maintainers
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

"""The pure decisions of foxglove_server: whitelists, names, values, accounting, settings."""

import pytest
from ship_los_mpc.core.config import build, ConfigError, iter_items
from ship_los_mpc.live import bridge
from ship_los_mpc.live.bridge import BridgeStats, client_channel_refusal, is_loopback, \
    parameter_name, ParameterValueError, split_parameter_name, SubscriptionBook, \
    to_ros_value, Whitelist
from ship_los_mpc.live.config import PATTERN_ITEMS, ServerConfig


def test_whitelist_patterns_match_whole_names():
    whitelist = Whitelist(['/guidance/.*', '/odom'])
    assert whitelist.allows('/guidance/path') and whitelist.allows('/odom')
    # Whole names only, as foxglove_bridge's regex_match.
    assert not whitelist.allows('/odom_raw') and not whitelist.allows('/x/guidance/path')
    assert not Whitelist([]).allows('/odom')
    assert Whitelist(['.*']).allows('/anything/at/all')


@pytest.mark.parametrize('address, loopback', [
    ('127.0.0.1', True), ('127.0.0.2', True), ('::1', True), ('localhost', True),
    ('0.0.0.0', False), ('192.168.1.5', False), ('::', False), ('example.com', False),
    ('', False)])
def test_loopback_addresses(address, loopback):
    assert is_loopback(address) is loopback


def test_parameter_names_are_node_dot_parameter():
    assert parameter_name('/mpc_controller', 'horizon') == '/mpc_controller.horizon'
    assert parameter_name('mpc_controller', 'horizon') == '/mpc_controller.horizon'
    assert split_parameter_name('/mpc_controller.horizon') == ('/mpc_controller', 'horizon')
    # Parameter names may hold dots; node names cannot.
    name = parameter_name('/ns/recorder', 'qos_overrides./clock.subscription.depth')
    assert split_parameter_name(name) == ('/ns/recorder',
                                          'qos_overrides./clock.subscription.depth')
    for bad in ('horizon', '/mpc_controller', '/.horizon', 'mpc.horizon', '/a/.x', '/a.',
                ''):
        with pytest.raises(ValueError):
            split_parameter_name(bad)


@pytest.mark.parametrize('ros_type, value, expected', [
    (bridge.INTEGER, 12, 12), (bridge.INTEGER, 12.0, 12), (bridge.DOUBLE, 5, 5.0),
    (bridge.DOUBLE, 4.8, 4.8), (bridge.BOOL, True, True), (bridge.STRING, 'los', 'los'),
    (bridge.DOUBLE_ARRAY, [1, 2.5], [1.0, 2.5]), (bridge.INTEGER_ARRAY, [1, 2.0], [1, 2]),
    (bridge.STRING_ARRAY, ['a'], ['a']), (bridge.BOOL_ARRAY, [False], [False]),
    (bridge.BYTE_ARRAY, b'\x01', b'\x01')])
def test_client_values_take_the_declared_type(ros_type, value, expected):
    converted = to_ros_value(ros_type, value)
    assert converted == expected and type(converted) is type(expected)
    if isinstance(expected, list):
        assert [type(v) for v in converted] == [type(v) for v in expected]


@pytest.mark.parametrize('ros_type, value', [
    (bridge.INTEGER, 2.5), (bridge.INTEGER, True), (bridge.INTEGER, '3'),
    (bridge.DOUBLE, True), (bridge.DOUBLE, 'x'), (bridge.BOOL, 1), (bridge.STRING, 3),
    (bridge.DOUBLE_ARRAY, 1.0), (bridge.DOUBLE_ARRAY, [1.0, 'x']),
    (bridge.INTEGER_ARRAY, [1.5]), (bridge.BYTE_ARRAY, 'ab'), (bridge.NOT_SET, 1)])
def test_values_that_do_not_fit_are_refused(ros_type, value):
    with pytest.raises(ParameterValueError):
        to_ros_value(ros_type, value)


def test_client_channels_are_checked():
    whitelist = Whitelist(['/guidance/waypoints'])
    path = 'nav_msgs/msg/Path'

    def refusal(topic='/guidance/waypoints', encoding='cdr', schema=path, ros_type=path,
                enabled=True):
        return client_channel_refusal(topic, encoding, schema, ros_type, enabled, whitelist)

    assert refusal() is None
    assert refusal(topic='guidance/waypoints') is None
    assert refusal(schema='nav_msgs/Path') is None
    assert 'disabled' in refusal(enabled=False)
    assert 'client_topic_whitelist' in refusal(topic='/vessel/pose')
    assert 'encoding' in refusal(encoding='json')
    assert "not the topic's type" in refusal(schema='std_msgs/msg/String')
    assert 'not a topic of the graph' in refusal(ros_type=None)


def test_dds_subscription_lives_while_a_client_subscribes():
    book = SubscriptionBook()
    assert book.add(1, '/odom')
    assert not book.add(2, '/odom')
    assert book.add(2, '/clock')
    assert book.topics() == ['/clock', '/odom'] and book.clients() == {1, 2}
    assert not book.remove(1, '/odom')
    assert not book.remove(1, '/odom')  # twice: ignored
    assert book.remove(2, '/odom')
    assert not book.remove(3, '/clock')  # never subscribed
    assert book.remove(2, '/clock')
    assert book.topics() == [] and book.clients() == set()


def test_stats_count_sequence_gaps_and_sdk_events():
    stats = BridgeStats()
    for sequence in (1, 2, 5, 6):
        stats.received('/odom', sequence, single_publisher=True)
    # Several publishers: their numbers interleave, no gap is counted.
    for sequence in (1, 7, 3):
        stats.received('/diagnostics', sequence, single_publisher=False)
    stats.restart('/odom')
    stats.received('/odom', 20, single_publisher=True)
    assert stats.forwarded == {'/odom': 5, '/diagnostics': 3}
    assert stats.dds_lost == {'/odom': 2}
    for message in ('Registered client 127.0.0.1:5000', 'Registered client 127.0.0.1:5001',
                    'outbox for client 127.0.0.1:5000 full', 'Unregistered client '
                    '127.0.0.1:5000', 'Invalid message from 127.0.0.1:5001: expected value',
                    'Started server on 127.0.0.1:8765'):
        stats.sdk_event(message)
    assert stats.clients == 1 and stats.queue_full == 1 and stats.invalid_client_messages == 1
    values = dict(stats.key_values(channels=4, subscribed=['/odom']))
    assert values['clients'] == '1' and values['channels'] == '4'
    assert values['forwarded'] == '8' and values['dds_lost'] == '2'
    assert values['dds_lost /odom'] == '2' and values['client_queue_full'] == '1'
    assert values['subscribed_topics'] == '/odom'


def test_server_defaults_are_the_safe_ones():
    config = build(ServerConfig, {})
    assert config.address == '127.0.0.1' and config.port == 8765
    assert not config.allow_remote and not config.allow_parameter_set
    assert not config.allow_client_publish
    assert config.client_topic_whitelist == ('/guidance/waypoints',)
    assert config.topic_whitelist == ('.*',) and config.param_whitelist == ('.*',)
    assert all(spec.read_only for *_, spec in iter_items(ServerConfig))
    assert set(PATTERN_ITEMS) <= {name for name, *_ in iter_items(ServerConfig)}


def test_remote_address_needs_allow_remote():
    with pytest.raises(ConfigError, match='allow_remote'):
        build(ServerConfig, {'address': '0.0.0.0'})
    assert build(ServerConfig, {'address': '0.0.0.0', 'allow_remote': True}).address == \
        '0.0.0.0'
    assert build(ServerConfig, {'address': '::1'}).address == '::1'


@pytest.mark.parametrize('values, name', [
    ({'topic_whitelist': ['(']}, 'topic_whitelist'),
    ({'param_whitelist': 'horizon'}, 'param_whitelist'),
    ({'client_topic_whitelist': [3]}, 'client_topic_whitelist'),
    ({'port': 70000}, 'port'), ({'send_queue_size': 1}, 'send_queue_size'),
    ({'allow_parameter_set': 'yes'}, 'allow_parameter_set'), ({'portt': 1}, 'portt')])
def test_bad_settings_are_refused_by_name(values, name):
    with pytest.raises(ConfigError) as error:
        build(ServerConfig, values)
    assert error.value.name == name
