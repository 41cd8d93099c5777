// A Foxglove WebSocket client built from Foxglove's own libraries (@foxglove/ws-protocol,
// @foxglove/rosmsg, @foxglove/rosmsg2-serialization), as the Foxglove app uses them.
//
//   node ws_client.mjs URL [--subscribe /a,/b] [--also /c] [--count N] [--clients K] [--vanish]
//                          [--timeout S] [--summary]
//
// Each of K clients connects, waits for the channels named by --subscribe, subscribes, decodes
// every message with the channel's ros2msg schema and stops after N messages per topic (or the
// timeout). --also: channels subscribed as well, whose messages are kept but not waited for. --vanish: the first client drops
// its TCP connection without a close handshake after its first message, and is not counted.
// Prints one JSON line per client: {"client", "channels": [{topic, schemaName, encoding}],
// "messages": {topic: [{logTime, message}]}, "errors": [...]}; exit 0 when every counted client
// got N messages on every topic, 1 otherwise. --summary: messages are decoded and counted, not
// kept ("counts": {topic: n} instead of "messages"); the client runs until the timeout or the
// server goes, and exits 0 unless a message failed to decode.
import wsProtocol from "@foxglove/ws-protocol";
import { parse } from "@foxglove/rosmsg";
import { MessageReader } from "@foxglove/rosmsg2-serialization";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;
// foxglove-sdk servers speak the ws-protocol spec under the name foxglove.sdk.v1 (the same
// messages as foxglove.websocket.v1, FoxgloveClient.SUPPORTED_SUBPROTOCOL, which they refuse).
const SUBPROTOCOL = "foxglove.sdk.v1";

function parseArgs(argv) {
  const args = { url: argv[0], subscribe: [], also: [], count: 1, clients: 1, vanish: false, timeout: 20,
    summary: false };
  for (let i = 1; i < argv.length; i++) {
    const a = argv[i];
    if (a === "--subscribe") args.subscribe = argv[++i].split(",").filter(Boolean);
    else if (a === "--also") args.also = argv[++i].split(",").filter(Boolean);
    else if (a === "--count") args.count = Number(argv[++i]);
    else if (a === "--clients") args.clients = Number(argv[++i]);
    else if (a === "--timeout") args.timeout = Number(argv[++i]);
    else if (a === "--vanish") args.vanish = true;
    else if (a === "--summary") args.summary = true;
    else throw new Error(`unknown argument ${a}`);
  }
  if (!args.url) throw new Error("usage: node ws_client.mjs URL [options]");
  return args;
}

function toJson(value) {
  return JSON.stringify(value, (_k, v) => {
    if (typeof v === "bigint") return Number(v);
    if (ArrayBuffer.isView(v)) return Array.from(v);
    return v;
  });
}

function runClient(index, args, vanish) {
  return new Promise((resolve) => {
    const result = { client: index, channels: [], messages: {}, counts: {}, errors: [] };
    const ws = new WebSocket(args.url, [SUBPROTOCOL]);
    const client = new FoxgloveClient({ ws });
    const byId = new Map(); // channel id -> {topic, reader}
    const bySub = new Map(); // subscription id -> channel id
    let done = false;
    const finish = () => {
      if (done) return;
      done = true;
      clearTimeout(timer);
      if (!vanish) client.close();
      resolve(result);
    };
    const timer = setTimeout(() => {
      if (!args.summary) result.errors.push(`timeout after ${args.timeout} s`);
      finish();
    }, args.timeout * 1000);
    const wanted = (topic) => args.subscribe.includes(topic) || args.also.includes(topic);
    const complete = () => args.subscribe.every((t) => (result.messages[t]?.length ?? 0) >= args.count);

    client.on("error", (err) => result.errors.push(String(err?.message ?? err)));
    client.on("close", () => finish());
    client.on("advertise", (channels) => {
      for (const ch of channels) {
        result.channels.push({ topic: ch.topic, schemaName: ch.schemaName, encoding: ch.encoding,
          schemaEncoding: ch.schemaEncoding, schema: ch.schema });
        if (!wanted(ch.topic)) continue;
        try {
          const reader = new MessageReader(parse(ch.schema, { ros2: true }));
          byId.set(ch.id, { topic: ch.topic, reader });
          bySub.set(client.subscribe(ch.id), ch.id);
        } catch (err) {
          result.errors.push(`${ch.topic}: cannot parse schema ${ch.schemaName}: ${err}`);
        }
      }
    });
    client.on("message", ({ subscriptionId, timestamp, data }) => {
      const channel = byId.get(bySub.get(subscriptionId));
      if (!channel) {
        result.errors.push(`message for unknown subscription ${subscriptionId}`);
        return;
      }
      if (vanish) {
        ws._socket?.destroy(); // gone without a close frame, as a killed browser tab
        done = true;
        clearTimeout(timer);
        resolve(result);
        return;
      }
      if (args.summary) {
        try {
          channel.reader.readMessage(data);
          result.counts[channel.topic] = (result.counts[channel.topic] ?? 0) + 1;
        } catch (err) {
          result.errors.push(`${channel.topic}: cannot decode: ${err}`);
        }
        return;
      }
      const list = (result.messages[channel.topic] ??= []);
      if (list.length >= args.count) return;
      try {
        list.push({ logTime: timestamp, message: channel.reader.readMessage(data) });
      } catch (err) {
        result.errors.push(`${channel.topic}: cannot decode: ${err}`);
      }
      if (complete()) finish();
    });
  });
}

const args = parseArgs(process.argv.slice(2));
const results = [];
if (args.vanish) await runClient(-1, args, true);
results.push(...(await Promise.all([...Array(args.clients).keys()].map((i) => runClient(i, args, false)))));
const cpu = process.cpuUsage();
for (const r of results) r.cpuSeconds = (cpu.user + cpu.system) / 1e6; // the whole process's
const text = results.map((r) => toJson(r) + "\n").join("");
const ok = results.every(
  (r) => r.errors.length === 0 &&
    (args.summary || args.subscribe.every((t) => (r.messages[t]?.length ?? 0) >= args.count)),
);
// exit once the (asynchronous) pipe has taken all of it
process.stdout.write(text, () => process.exit(ok ? 0 : 1));
