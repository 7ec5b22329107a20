// Read a bag of the cell with the readers Foxglove uses, and say what they found, as JSON.
//
// usage: node read_bag.mjs BAG [--all]
//
// BAG is a rosbag2 folder (its metadata.yaml names the .mcap) or an .mcap file. The file is
// read twice, each way Foxglove reads an MCAP file:
// - indexed: @mcap/core's McapIndexedReader over the summary (a finished file), with the
//   metadata and attachments it indexes;
// - stream: @mcap/core's McapStreamReader, record by record (what a file cut short, which
//   has no summary, still gives; "complete" says whether the file ended as MCAP ends).
// Chunks are decompressed by @mcap/support's handlers (zstd, lz4, bz2). Each schema (ros2msg)
// is parsed by @foxglove/rosmsg's parse(text, {ros2: true}) and each message decoded by
// @foxglove/rosmsg2-serialization's MessageReader, as Foxglove's ROS 2 support does.
//
// Per topic, each way: the message count, the schema's name and encoding, the channel's
// message encoding, the offered QoS found in its metadata (offered_qos_profiles, as rosbag2
// writes it), decode errors (count and the first), messages whose CDR had bytes left over
// after decoding (how many, and the most: rmw_fastrtps pads a message to 4 bytes, so up to 3
// are its padding, more a schema that does not fit the data), and the decoded messages by
// their sequence number: the first and the last, or with --all every one, each with its log
// and publish time [ns].
//
// In the JSON: an int64 as {"$bigint": "..."} and a NaN or infinity as {"$float": "NaN"},
// which JSON has no number for; typed arrays as arrays.

import { open, readdir, readFile, stat } from 'node:fs/promises';
import path from 'node:path';

import { parse } from '@foxglove/rosmsg';
import { MessageReader } from '@foxglove/rosmsg2-serialization';
import { McapIndexedReader, McapStreamReader } from '@mcap/core';
import { FileHandleReadable } from '@mcap/nodejs';
import { loadDecompressHandlers } from '@mcap/support';

// rmw's enum values, as rosbag2 writes them (rmw_qos_durability_policy_e, ..._reliability_...)
const DURABILITY = { 0: 'system_default', 1: 'transient_local', 2: 'volatile', 3: 'unknown' };
const RELIABILITY = { 0: 'system_default', 1: 'reliable', 2: 'best_effort', 3: 'unknown' };
const READ_SIZE = 1 << 20;

async function bagFile(bag) {
  if (!(await stat(bag)).isDirectory()) {
    return bag;
  }
  try {
    const metadata = await readFile(path.join(bag, 'metadata.yaml'), 'utf8');
    const match = metadata.match(/relative_file_paths:\s*\n\s*-\s*(\S+)/);
    if (match) {
      return path.join(bag, match[1]);
    }
  } catch {
    // no metadata.yaml: the folder's one .mcap file
  }
  const files = (await readdir(bag)).filter((name) => name.endsWith('.mcap'));
  if (files.length !== 1) {
    throw new Error(`${bag}: a folder without one .mcap file in it`);
  }
  return path.join(bag, files[0]);
}

// The first profile's value of `key` in an offered_qos_profiles text, by name.
function qosPolicy(text, key, names) {
  if (text === undefined) {
    return null;
  }
  const match = text.match(new RegExp(`^[-\\s]*${key}:\\s*(\\S+)`, 'm'));
  if (!match) {
    return null;
  }
  return names[match[1]] ?? match[1].toLowerCase();
}

// A decoded value as JSON can hold it.
function plain(value) {
  if (typeof value === 'bigint') {
    return { $bigint: value.toString() };
  }
  if (typeof value === 'number') {
    return Number.isFinite(value) ? value : { $float: String(value) };
  }
  if (ArrayBuffer.isView(value)) {
    return Array.from(value, plain);
  }
  if (Array.isArray(value)) {
    return value.map(plain);
  }
  if (value !== null && typeof value === 'object') {
    return Object.fromEntries(Object.entries(value).map(([key, v]) => [key, plain(v)]));
  }
  return value;
}

// Decoders of a file's schemas and the per-topic tally, fed with its records either way.
class Tally {
  constructor(all) {
    this.all = all;
    this.schemas = new Map();
    this.channels = new Map();
    this.decoders = new Map();
    this.topics = {};
  }

  addSchema(schema) {
    this.schemas.set(schema.id, schema);
  }

  addChannel(channel) {
    this.channels.set(channel.id, channel);
    const schema = this.schemas.get(channel.schemaId);
    const qos = channel.metadata.get('offered_qos_profiles');
    this.topics[channel.topic] ??= {
      count: 0,
      schema: schema?.name ?? null,
      schema_encoding: schema?.encoding ?? null,
      message_encoding: channel.messageEncoding,
      has_offered_qos_profiles: qos !== undefined,
      durability: qosPolicy(qos, 'durability', DURABILITY),
      reliability: qosPolicy(qos, 'reliability', RELIABILITY),
      decode_errors: 0,
      first_error: null,
      trailing_bytes: 0,
      trailing_bytes_max: 0,
      messages: {},
    };
  }

  decoder(channel) {
    if (!this.decoders.has(channel.id)) {
      const schema = this.schemas.get(channel.schemaId);
      let decoder;
      try {
        if (schema === undefined) {
          throw new Error(`channel ${channel.topic} has no schema (id ${channel.schemaId})`);
        }
        if (schema.encoding !== 'ros2msg' || channel.messageEncoding !== 'cdr') {
          throw new Error(`schema ${schema.encoding} / messages ${channel.messageEncoding}: ` +
                          'not ros2msg / cdr');
        }
        const text = new TextDecoder().decode(schema.data);
        decoder = { reader: new MessageReader(parse(text, { ros2: true })) };
      } catch (error) {
        decoder = { error: `schema: ${error.message}` };
      }
      this.decoders.set(channel.id, decoder);
    }
    return this.decoders.get(channel.id);
  }

  addMessage(message) {
    const channel = this.channels.get(message.channelId);
    const topic = this.topics[channel.topic];
    topic.count += 1;
    const decoder = this.decoder(channel);
    let decoded;
    try {
      if (decoder.error !== undefined) {
        throw new Error(decoder.error);
      }
      decoded = decoder.reader.readMessage(message.data);
      if (decoder.reader.lastReadHadTrailingBytes()) {
        topic.trailing_bytes += 1;
        const left = message.data.byteLength - decoder.reader.lastReadByteLength();
        topic.trailing_bytes_max = Math.max(topic.trailing_bytes_max, left);
      }
    } catch (error) {
      topic.decode_errors += 1;
      topic.first_error ??= `message ${message.sequence}: ${error.message}`;
      return;
    }
    const entry = {
      log_time: plain(message.logTime),
      publish_time: plain(message.publishTime),
      message: plain(decoded),
    };
    const kept = Object.keys(topic.messages).map(Number);
    if (this.all || kept.length < 2) {
      topic.messages[message.sequence] = entry;
    } else if (message.sequence < Math.min(...kept)) {
      delete topic.messages[Math.min(...kept)];
      topic.messages[message.sequence] = entry;
    } else if (message.sequence > Math.max(...kept)) {
      delete topic.messages[Math.max(...kept)];
      topic.messages[message.sequence] = entry;
    }
  }
}

async function readIndexed(file, decompressHandlers, all) {
  const handle = await open(file, 'r');
  try {
    const reader = await McapIndexedReader.Initialize({
      readable: new FileHandleReadable(handle), decompressHandlers,
    });
    const tally = new Tally(all);
    for (const schema of reader.schemasById.values()) {
      tally.addSchema(schema);
    }
    for (const channel of reader.channelsById.values()) {
      tally.addChannel(channel);
    }
    for await (const message of reader.readMessages()) {
      tally.addMessage(message);
    }
    const metadata = [];
    for await (const record of reader.readMetadata()) {
      metadata.push(record.name);
    }
    const attachments = [];
    for await (const record of reader.readAttachments()) {
      attachments.push({ name: record.name, media_type: record.mediaType });
    }
    return {
      profile: reader.header.profile,
      library: reader.header.library,
      statistics_message_count: plain(reader.statistics?.messageCount ?? null),
      metadata,
      attachments,
      topics: tally.topics,
    };
  } catch (error) {
    return { error: error.message };
  } finally {
    await handle.close();
  }
}

async function readStream(file, decompressHandlers, all) {
  const reader = new McapStreamReader({ decompressHandlers });
  const tally = new Tally(all);
  const result = { complete: false, error: null, metadata: [], attachments: [] };
  const handle = await open(file, 'r');
  try {
    const buffer = new Uint8Array(READ_SIZE);
    for (;;) {
      const { bytesRead } = await handle.read(buffer, 0, READ_SIZE, null);
      if (bytesRead === 0) {
        break;
      }
      reader.append(buffer.slice(0, bytesRead));
      for (let record; (record = reader.nextRecord()) !== undefined;) {
        if (record.type === 'Header') {
          result.profile = record.profile;
          result.library = record.library;
        } else if (record.type === 'Schema') {
          tally.addSchema(record);
        } else if (record.type === 'Channel') {
          tally.addChannel(record);
        } else if (record.type === 'Message') {
          tally.addMessage(record);
        } else if (record.type === 'Metadata') {
          result.metadata.push(record.name);
        } else if (record.type === 'Attachment') {
          result.attachments.push({ name: record.name, media_type: record.mediaType });
        }
      }
    }
    result.complete = reader.done();
  } catch (error) {
    result.error = error.message;     // a record that is not what MCAP says it is
  } finally {
    await handle.close();
  }
  result.bytes_left = reader.bytesRemaining();
  result.topics = tally.topics;
  return result;
}

async function main(argv) {
  const args = argv.filter((arg) => arg !== '--all');
  if (args.length !== 1) {
    process.stderr.write('usage: node read_bag.mjs BAG [--all]\n');
    return 2;
  }
  const all = argv.includes('--all');
  const file = await bagFile(args[0]);
  const decompressHandlers = await loadDecompressHandlers();
  const report = {
    file,
    readers: {
      indexed: await readIndexed(file, decompressHandlers, all),
      stream: await readStream(file, decompressHandlers, all),
    },
  };
  process.stdout.write(JSON.stringify(report) + '\n');
  return 0;
}

try {
  process.exitCode = await main(process.argv.slice(2));
} catch (error) {
  process.stderr.write(`read_bag.mjs: ${error.message}\n`);
  process.exitCode = 1;
}
