// Read a rosbag2 MCAP as Foxglove does (@mcap/core, @mcap/support's decompressors,
// @foxglove/rosmsg, @foxglove/rosmsg2-serialization) and decode every message of every channel.
//
//   node decode_bag.mjs FILE.mcap
//
// Prints one JSON object: {profile, channels: {topic: {schemaName, schemaEncoding,
// messageEncoding, metadata, count, errors: [first few]}}, decoded, failed}; exit 0 when every
// message decoded, 1 otherwise.
import { open } from "node:fs/promises";
import { McapIndexedReader } from "@mcap/core";
import { loadDecompressHandlers } from "@mcap/support";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";

const file = process.argv[2];
if (!file) throw new Error("usage: node decode_bag.mjs FILE.mcap");
const handle = await open(file, "r");
const size = BigInt((await handle.stat()).size);
const readable = {
  size: async () => size,
  read: async (offset, length) => {
    const buffer = new Uint8Array(Number(length));
    await handle.read(buffer, 0, buffer.length, Number(offset));
    return buffer;
  },
};
const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers: await loadDecompressHandlers() });
const decoder = new TextDecoder();
const channels = {};
const readers = new Map();
for (const [id, ch] of reader.channelsById) {
  const schema = reader.schemasById.get(ch.schemaId);
  const entry = (channels[ch.topic] = {
    schemaName: schema?.name, schemaEncoding: schema?.encoding, messageEncoding: ch.messageEncoding,
    metadata: Object.fromEntries(ch.metadata), count: 0, errors: [],
  });
  try {
    if (schema?.encoding !== "ros2msg" || ch.messageEncoding !== "cdr") {
      throw new Error(`not ros2msg / cdr: ${schema?.encoding} / ${ch.messageEncoding}`);
    }
    readers.set(id, new MessageReader(parse(decoder.decode(schema.data), { ros2: true })));
  } catch (err) {
    entry.errors.push(`schema: ${err}`);
  }
}
let decoded = 0;
let failed = 0;
for await (const message of reader.readMessages()) {
  const entry = channels[reader.channelsById.get(message.channelId).topic];
  try {
    const r = readers.get(message.channelId);
    if (!r) throw new Error("no reader for the channel");
    r.readMessage(message.data);
    entry.count += 1;
    decoded += 1;
  } catch (err) {
    failed += 1;
    if (entry.errors.length < 3) entry.errors.push(`message ${message.sequence}: ${err}`);
  }
}
await handle.close();
const text = JSON.stringify({ profile: reader.header.profile, channels, decoded, failed }) + "\n";
process.stdout.write(text, () => process.exit(failed === 0 ? 0 : 1));
