"""Checks that a bag directory follows rosbag2's conventions, for any bag (tests share them)."""
import struct
import zlib
from pathlib import Path

import yaml
from mcap.reader import make_reader
from mcap.records import Chunk, MessageIndex
from mcap.stream_reader import StreamReader
from mcap.opcode import Opcode
from rosbags.highlevel import AnyReader


def check_rosbag2_conventions(directory):
    """Assert that ``directory`` is a rosbag2 MCAP bag that rosbag2 and rosbags read: one MCAP
    file with a valid summary CRC, statistics that count its messages, message indexes that
    point at their messages, metadata.yaml (version 9) listing that file with the same counts,
    and every message decodable by rosbags with the definitions stored in the bag. Returns the
    message count."""
    directory = Path(directory)
    info = yaml.safe_load((directory / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    (name,) = info['relative_file_paths']
    path = directory / name
    data = path.read_bytes()
    footer = len(data) - 8 - 29
    summary_start, _, crc = struct.unpack_from('<QQI', data, footer + 9)
    assert zlib.crc32(data[summary_start:footer + 25]) == crc
    with open(path, 'rb') as stream:
        summary = make_reader(stream, validate_crcs=True).get_summary()
    count = summary.statistics.message_count
    assert info['message_count'] == count == info['files'][0]['message_count']
    counts = {summary.channels[i].topic: n
              for i, n in summary.statistics.channel_message_counts.items()}
    assert {t['topic_metadata']['name']: t['message_count']
            for t in info['topics_with_message_count'] if t['message_count']} == \
        {topic: n for topic, n in counts.items() if n}
    with open(path, 'rb') as stream:
        records = list(StreamReader(stream, emit_chunks=True).records)
    chunk, indexed = None, 0
    for record in records:
        if isinstance(record, Chunk):
            chunk = record
        elif isinstance(record, MessageIndex):
            for log_time, offset in record.records:
                opcode, _, channel, _, time = struct.unpack_from('<BQHIQ', chunk.data, offset)
                assert (opcode, channel, time) == (Opcode.MESSAGE, record.channel_id, log_time)
                indexed += 1
    assert indexed == count
    decoded = 0
    with AnyReader([directory]) as reader:
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            decoded += 1
    assert decoded == count
    return count
