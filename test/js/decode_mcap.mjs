#!/usr/bin/env node
// Decode a ship_los_mpc MCAP recording with Foxglove's own packages and print a JSON summary.
//
// Usage: node decode_mcap.mjs FILE.mcap [--reader indexed|stream] [--dump] [--allow-truncated]
//
//   --reader indexed  (default) McapIndexedReader: needs the summary section and footer, reads
//                     the chunks through the chunk indexes and checks the per-channel counts
//                     against the file's Statistics record.
//   --reader stream   McapStreamReader: reads the bytes front to back, as Foxglove does for a
//                     recording without an index; a file cut short yields its complete chunks.
//   --dump            Also print every decoded message: messages[topic] = [[log_time, msg], ...]
//                     in the reader's order (log_time as a decimal string, ns).
//   --allow-truncated A file that ends before its footer is not a failure (stream reader only).
//
// Every schema is parsed with @foxglove/rosmsg parse(text, {ros2: true}) and every message
// decoded with @foxglove/rosmsg2-serialization MessageReader. The exit code is 0 only if every
// message decoded, consumed its whole CDR payload (up to the 4-byte end padding), and the file
// was complete (or --allow-truncated). JSON cannot hold NaN, infinities, typed arrays or bigints:
// they are written as the strings "NaN", "Infinity", "-Infinity", as plain arrays, and as numbers
// (strings beyond 2^53) so the Python side can compare values exactly.

import { open } from 'node:fs/promises';
import { createReadStream } from 'node:fs';
import { McapIndexedReader, McapStreamReader } from '@mcap/core';
import { loadDecompressHandlers } from '@mcap/support';
import { parse } from '@foxglove/rosmsg';
import { MessageReader } from '@foxglove/rosmsg2-serialization';
import { plain } from './plain.mjs';

const USAGE = 'usage: decode_mcap.mjs FILE.mcap [--reader indexed|stream] [--dump] ' +
  '[--allow-truncated]';

function parseArgs(argv) {
  const args = { file: undefined, reader: 'indexed', dump: false, allowTruncated: false };
  for (let i = 0; i < argv.length; i += 1) {
    const arg = argv[i];
    if (arg === '--reader') {
      args.reader = argv[(i += 1)];
    } else if (arg === '--dump') {
      args.dump = true;
    } else if (arg === '--allow-truncated') {
      args.allowTruncated = true;
    } else if (arg.startsWith('--') || args.file !== undefined) {
      throw new Error(`unexpected argument ${arg}\n${USAGE}`);
    } else {
      args.file = arg;
    }
  }
  if (args.file === undefined || !['indexed', 'stream'].includes(args.reader)) {
    throw new Error(USAGE);
  }
  return args;
}

// A few fields per message type, for a human reading the summary.
function sample(schemaName, first, last) {
  switch (schemaName) {
    case 'nav_msgs/msg/Odometry':
      return { first_position: plain(first.pose.pose.position),
        last_position: plain(last.pose.pose.position),
        last_twist_linear: plain(last.twist.twist.linear) };
    case 'sensor_msgs/msg/JointState':
      return { name: plain(last.name), last_position: plain(last.position) };
    case 'diagnostic_msgs/msg/DiagnosticArray':
      return { first_status_name: first.status.length > 0 ? first.status[0].name : null,
        first_status_keys: first.status.length > 0 ?
          first.status[0].values.map((kv) => kv.key) : [] };
    case 'std_msgs/msg/Float64':
    case 'std_msgs/msg/Bool':
      return { first_data: plain(first.data), last_data: plain(last.data) };
    case 'nav_msgs/msg/Path':
      return { last_poses: last.poses.length };
    case 'rosgraph_msgs/msg/Clock':
      return { first_clock: plain(first.clock), last_clock: plain(last.clock) };
    default:
      return {};
  }
}

class Decoder {
  constructor(dump) {
    this.dump = dump;
    this.schemas = new Map();
    this.channels = new Map();
    this.topics = {};
    this.messages = {};
    this.failures = [];
  }

  // The summary section repeats the data section's Schema and Channel records.
  addSchema(schema) {
    if (!this.schemas.has(schema.id)) this.schemas.set(schema.id, schema);
  }

  addChannel(channel) {
    if (this.channels.has(channel.id)) return;
    const schema = this.schemas.get(channel.schemaId);
    const entry = { schema: schema ? schema.name : null,
      schema_encoding: schema ? schema.encoding : null,
      message_encoding: channel.messageEncoding, count: 0,
      first_log_time: null, last_log_time: null, max_padding: 0 };
    let reader = null;
    if (schema === undefined) {
      this.failures.push(`${channel.topic}: channel ${channel.id} has no schema`);
    } else if (schema.encoding !== 'ros2msg' || channel.messageEncoding !== 'cdr') {
      this.failures.push(`${channel.topic}: schema encoding ${schema.encoding} / message ` +
        `encoding ${channel.messageEncoding}, expected ros2msg / cdr`);
    } else {
      try {
        const text = new TextDecoder('utf-8', { fatal: true }).decode(schema.data);
        reader = new MessageReader(parse(text, { ros2: true }));
      } catch (error) {
        this.failures.push(`${channel.topic}: schema ${schema.name} does not parse: ${error}`);
      }
    }
    this.channels.set(channel.id, { topic: channel.topic, reader, entry, first: null,
      last: null });
    this.topics[channel.topic] = entry;
    if (this.dump) this.messages[channel.topic] = [];
  }

  addMessage(message) {
    const channel = this.channels.get(message.channelId);
    if (channel === undefined) {
      this.failures.push(`message on unknown channel ${message.channelId}`);
      return;
    }
    const { entry } = channel;
    entry.count += 1;
    if (channel.reader === null) return;
    let decoded;
    try {
      decoded = channel.reader.readMessage(message.data);
    } catch (error) {
      this.failures.push(`${channel.topic}: message ${entry.count} (log time ` +
        `${message.logTime}) does not decode: ${error}`);
      return;
    }
    // CDR pads the payload to a multiple of 4 bytes with zeros; more left over means the
    // schema describes fewer fields than were serialized.
    const used = channel.reader.lastReadByteLength();
    const rest = message.data.subarray(used);
    if (rest.length >= 4 || rest.some((byte) => byte !== 0)) {
      this.failures.push(`${channel.topic}: message ${entry.count} has ${rest.length} ` +
        `bytes after the decoded fields (${message.data.length} in all)`);
    }
    entry.max_padding = Math.max(entry.max_padding, rest.length);
    const logTime = message.logTime.toString();
    if (entry.first_log_time === null) entry.first_log_time = logTime;
    entry.last_log_time = logTime;
    if (channel.first === null) channel.first = decoded;
    channel.last = decoded;
    if (this.dump) this.messages[channel.topic].push([logTime, plain(decoded)]);
  }

  finish() {
    for (const channel of this.channels.values()) {
      if (channel.first !== null) {
        channel.entry.sample = sample(channel.entry.schema, channel.first, channel.last);
      }
    }
  }
}

async function readIndexed(path, decoder, decompressHandlers, result) {
  const handle = await open(path, 'r');
  try {
    const readable = {
      size: async () => BigInt((await handle.stat()).size),
      read: async (offset, size) => {
        const buffer = new Uint8Array(Number(size));
        const { bytesRead } = await handle.read(buffer, 0, buffer.length, Number(offset));
        if (bytesRead !== buffer.length) {
          throw new Error(`short read at ${offset}: ${bytesRead} of ${size} bytes`);
        }
        return buffer;
      },
    };
    const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
    result.profile = reader.header.profile;
    result.library = reader.header.library;
    result.chunks = reader.chunkIndexes.length;
    result.compression = [...new Set(reader.chunkIndexes.map((c) => c.compression))].sort();
    for (const schema of reader.schemasById.values()) decoder.addSchema(schema);
    for (const channel of reader.channelsById.values()) decoder.addChannel(channel);
    for await (const message of reader.readMessages({ validateCrcs: true })) {
      decoder.addMessage(message);
    }
    result.complete = true;
    const counts = reader.statistics ? reader.statistics.channelMessageCounts : undefined;
    if (counts === undefined) {
      decoder.failures.push('the summary has no Statistics record');
    } else {
      for (const [id, channel] of reader.channelsById) {
        const expected = Number(counts.get(id) ?? 0n);
        const got = decoder.topics[channel.topic].count;
        if (expected !== got) {
          decoder.failures.push(`${channel.topic}: Statistics says ${expected} messages, ` +
            `the chunks hold ${got}`);
        }
      }
    }
  } finally {
    await handle.close();
  }
}

async function readStream(path, decoder, decompressHandlers, result) {
  const reader = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  const compressions = new Set();
  let chunks = 0;
  const consume = () => {
    for (let record; (record = reader.nextRecord()) !== undefined;) {
      switch (record.type) {
        case 'Header':
          result.profile = record.profile;
          result.library = record.library;
          break;
        case 'Schema':
          decoder.addSchema(record);
          break;
        case 'Channel':
          decoder.addChannel(record);
          break;
        case 'Message':
          decoder.addMessage(record);
          break;
        case 'ChunkIndex':
          // Chunks themselves are unpacked inside the reader; the index names each one.
          chunks += 1;
          compressions.add(record.compression);
          break;
        default:
          break;
      }
    }
  };
  // Fed in pieces, as a download would arrive, so records straddle the appends.
  for await (const piece of createReadStream(path, { highWaterMark: 16 * 1024 })) {
    reader.append(new Uint8Array(piece.buffer, piece.byteOffset, piece.byteLength));
    consume();
  }
  result.complete = reader.done();
  result.bytes_unparsed = reader.bytesRemaining();
  if (result.complete) {
    result.chunks = chunks;
    result.compression = [...compressions].sort();
  }
}

async function main() {
  let args;
  try {
    args = parseArgs(process.argv.slice(2));
  } catch (error) {
    process.stderr.write(`${error.message}\n`);
    return 2;
  }
  const decoder = new Decoder(args.dump);
  const result = { file: args.file, reader: args.reader, complete: false, error: null };
  try {
    const decompressHandlers = await loadDecompressHandlers();
    if (args.reader === 'indexed') {
      await readIndexed(args.file, decoder, decompressHandlers, result);
    } else {
      await readStream(args.file, decoder, decompressHandlers, result);
    }
  } catch (error) {
    result.error = String(error && error.message ? error.message : error);
    decoder.failures.push(`reading stopped: ${result.error}`);
  }
  decoder.finish();
  if (!result.complete && !args.allowTruncated && result.error === null) {
    decoder.failures.push('the file ends before its footer');
  }
  result.message_count = Object.values(decoder.topics).reduce((sum, t) => sum + t.count, 0);
  result.topics = decoder.topics;
  result.failures = decoder.failures;
  if (args.dump) result.messages = decoder.messages;
  process.stdout.write(`${JSON.stringify(result, null, args.dump ? undefined : 2)}\n`);
  return decoder.failures.length === 0 ? 0 : 1;
}

process.exitCode = await main();
