"""Damaged and unreadable inputs: read what is readable and say so, or an error naming the file."""

from __future__ import annotations

from pathlib import Path
import shutil

import numpy as np
import pytest

from spring_balance_ros.bag.analysis import analyse_input, AnalysisOptions
from spring_balance_ros.bag.cdr import encode_float64, encode_joint_states
from spring_balance_ros.bag.reader import BagError, BagReader
from spring_balance_ros.bag.writer import write_raw_bag
from spring_balance_ros.cli import main

COUNT = 3000
JOINT_STATE = 'sensor_msgs/msg/JointState'


@pytest.fixture(scope='module')
def bags(tmp_path_factory, default_model):
    """A complete recording in each storage (3000 messages, about 0.5 MB)."""
    folder = tmp_path_factory.mktemp('damaged')
    log = 10**18 + np.arange(COUNT, dtype=np.int64) * 10_000_000
    q = np.column_stack([np.linspace(0, 1, COUNT)] * 3)
    data = encode_joint_states(log // 10**9, log % 10**9, 'base', default_model.joint_names,
                               np.zeros((COUNT, 0)), position=q)
    for storage in ('mcap', 'sqlite3'):
        write_raw_bag(folder / storage, '/joint_states', JOINT_STATE, log, data,
                      storage=storage)
    return folder


def cut(source: Path, target: Path, fraction: float) -> Path:
    content = source.read_bytes()
    target.write_bytes(content[:int(len(content) * fraction)])
    return target


@pytest.mark.parametrize('storage, suffix', [('mcap', '.mcap'), ('sqlite3', '.db3')])
def test_a_truncated_file_is_read_as_far_as_it_goes(tmp_path, bags, default_model, storage,
                                                    suffix):
    whole = bags / storage / f'{storage}{suffix}'
    damaged = cut(whole, tmp_path / f'cut{suffix}', 0.6)
    summary = analyse_input(damaged, default_model, output=tmp_path / 'out').summary
    assert not summary.complete
    assert str(damaged) in ' '.join(summary.problems)
    assert 0.3 * COUNT < summary.messages < 0.7 * COUNT
    # what was read is the recording's beginning, each message evaluated or counted
    assert summary.evaluated + sum(summary.skipped.values()) == summary.messages
    assert summary.start_log_ns == 10**18


def test_a_truncated_file_in_a_bag_directory(tmp_path, bags, default_model):
    folder = tmp_path / 'bag'
    folder.mkdir()
    shutil.copyfile(bags / 'mcap' / 'metadata.yaml', folder / 'metadata.yaml')
    cut(bags / 'mcap' / 'mcap.mcap', folder / 'mcap.mcap', 0.5)
    summary = analyse_input(folder, default_model).summary
    assert not summary.complete and 0 < summary.evaluated < COUNT
    assert any('mcap.mcap' in problem for problem in summary.problems)


def test_a_directory_without_metadata_reads_its_files(tmp_path, bags, default_model):
    folder = tmp_path / 'bag'
    folder.mkdir()
    shutil.copyfile(bags / 'sqlite3' / 'sqlite3.db3', folder / 'recording_0.db3')
    summary = analyse_input(folder, default_model).summary
    assert summary.evaluated == COUNT and summary.complete


def test_the_cli_says_the_bag_was_damaged(tmp_path, bags, capsys):
    damaged = cut(bags / 'mcap' / 'mcap.mcap', tmp_path / 'cut.mcap', 0.7)
    assert main.main(['bag', str(damaged)]) == 0
    out = capsys.readouterr().out
    assert 'WARNING' in out and str(damaged) in out


@pytest.mark.parametrize('content, reason', [
    (b'', 'empty'),
    (b'not a bag at all, just some text\n' * 10, 'neither MCAP nor sqlite3'),
    (b'\x89MCAP0\r\n', 'no readable channel'),
    (b'SQLite format 3\x00' + bytes(200), 'sqlite3'),
])
def test_an_unreadable_file_is_an_error_naming_it(tmp_path, default_model, capsys,
                                                  content, reason):
    path = tmp_path / 'broken.mcap'
    path.write_bytes(content)
    with pytest.raises(BagError, match=reason) as error:
        analyse_input(path, default_model)
    assert str(path) in str(error.value)
    assert main.main(['bag', str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(path) in err[0]


def test_missing_inputs_topics_and_types(tmp_path, bags, default_model):
    with pytest.raises(BagError, match='no such file'):
        BagReader(tmp_path / 'nothing')
    empty = tmp_path / 'empty'
    empty.mkdir()
    with pytest.raises(BagError, match='without a rosbag2 storage file'):
        BagReader(empty)
    with pytest.raises(BagError, match=r"no topic '/other' \(topics: /joint_states\)"):
        analyse_input(bags / 'mcap', default_model, options=AnalysisOptions(topic='/other'))
    write_raw_bag(tmp_path / 'floats', '/joint_states', 'std_msgs/msg/Float64', [1, 2],
                  encode_float64([1.0, 2.0]))
    with pytest.raises(BagError, match='is std_msgs/msg/Float64, not sensor_msgs'):
        analyse_input(tmp_path / 'floats', default_model)
