#!/usr/bin/env node
// Writes a small session the way the C++ pipeline would record it, to self-test
// check_mcap.mjs without the C++ side:
//   OUT/S1/imu.csv, OUT/S1/wheel.csv, OUT/S1/cmd.csv   source files
//   OUT/fixture.yaml                                    the session manifest
//   OUT/fixture.mcap                                    the recording: zstd chunks, summary,
//       schemas = the project's IDL as embedded by idl/embed_idl.cmake (encoding omgidl),
//       messages = CDR (XCDR1, little endian, header 00 01 00 00) from MessageWriter.
//
//   node make_fixture.mjs OUT_DIR [--compression zstd|lz4|none]
//
// makeFixture() takes hooks so the self-test can break one thing at a time.
import { execFileSync } from "node:child_process";
import fs from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";

import { McapWriter, TempBuffer } from "@mcap/core";
import { parseIDL } from "@foxglove/omgidl-parser";
import { MessageWriter } from "@foxglove/omgidl-serialization";

import { DEFAULT_IDL_DIR, TOPIC_TYPES, idlTextForType, zstdCompressChunk } from "./common.mjs";

const SESSION_ID = "fixture-S1";
const VEHICLE_ID = "fixture-car";
const EPOCH_S = 1650775094n;
const BATCH_NS = 20000000n;           // a batch spans at most 20 ms of source time
const WHEEL_PERIOD_PS = 39062500n;    // 25.6 kHz, exact in ps
const START_NS = EPOCH_S * 1000000000n + 754309241n;

function rng(seed) { // mulberry32, seeded: the fixture is the same every run
  let a = seed >>> 0;
  return () => {
    a = (a + 0x6d2b79f5) >>> 0;
    let t = a;
    t = Math.imul(t ^ (t >>> 15), t | 1);
    t ^= t + Math.imul(t ^ (t >>> 7), t | 61);
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

// Numbers as a logger writes them: shortest round-trip text, with some -0.0, integers
// and exponents among them.
function numberText(rand, x) {
  const u = rand();
  if (u < 0.04) return "-0.0";
  if (u < 0.08) return String(Math.round(x));
  if (u < 0.12) return (x / 1e7).toExponential();
  return String(x);
}

function lz4CompressChunk(data) {
  return { compression: "lz4", compressedData: new Uint8Array(execFileSync("lz4", ["-c", "-q", "-9"], { input: data })) };
}

export function lz4Available() {
  try { execFileSync("lz4", ["--version"], { stdio: "ignore" }); return true; } catch { return false; }
}

function sessionData() {
  const rand = rng(20240425);
  const nsText = (t) => [(t / 1000000000n).toString(), (t % 1000000000n).toString()];
  // imu: irregular ~44 Hz, s + ns columns
  const imu = { header: ["", "s", "ns", "ax", "wz", "temp"], rows: [] };
  let t = START_NS;
  for (let i = 0; i < 45; i++) {
    t += BigInt(Math.round(18e6 + rand() * 9e6));
    imu.rows.push({ t, cells: ["0", ...nsText(t), numberText(rand, (rand() - 0.5) * 2.5), numberText(rand, (rand() - 0.5) * 400), (24 + rand()).toFixed(3)] });
  }
  // wheel force: uniform 25.6 kHz, one time column in us counted from the epoch in the manifest
  const wheel = { header: ["t_us", "fz"], rows: [] };
  const wheelEpochNs = EPOCH_S * 1000000000n;
  const wheelFirst = START_NS + 5000000n;
  for (let k = 0n; k < 5120n; k++) {
    const tk = wheelFirst + (k * WHEEL_PERIOD_PS + 500n) / 1000n;
    const rel = tk - wheelEpochNs;
    const us = `${rel / 1000n}.${(rel % 1000n).toString().padStart(3, "0")}`;
    wheel.rows.push({ t: tk, cells: [us, numberText(rand, 8.2 + Math.sin(Number(k) / 40) * 3 + rand() * 0.01)] });
  }
  // by-wire commands: ~33 Hz, s + ns, V (m/s) and delta (rad, positive to the right: flipped)
  const cmd = { header: ["", "s", "ns", "V", "delta"], rows: [] };
  t = START_NS + 27000000n;
  for (let i = 0; i < 33; i++) {
    t += BigInt(Math.round(28e6 + rand() * 4e6));
    cmd.rows.push({ t, cells: ["0", ...nsText(t), String(1.4 + rand() * 0.1), String((rand() - 0.5) * 0.6)] });
  }
  return { imu, wheel, cmd, wheelEpochNs };
}

const CHANNELS = [
  // name, file, column, quantity, unit, source_unit, scale, offset, rate, role, body, location, axis
  ["imu.accel.x", "imu", "ax", "acceleration", "m/s^2", "g", 9.80665, 0, 0, "", "chassis", "imu", "x"],
  ["imu.gyro.z", "imu", "wz", "angular_velocity", "rad/s", "deg/s", -Math.PI / 180, 0, 0, "", "chassis", "imu", "z"],
  ["imu.temperature", "imu", "temp", "temperature", "K", "degC", 1, 273.15, 0, "", "chassis", "imu", ""],
  ["wheel.fl.fz", "wheel", "fz", "force", "N", "N", 1, 0, 25600, "", "wheel_fl", "hub", "z"],
  ["cmd.speed", "cmd", "V", "velocity", "m/s", "m/s", 1, 0, 0, "speed_command", "chassis", "", "x"],
  ["cmd.steer", "cmd", "delta", "angle", "rad", "rad", -1, 0, 0, "steering_angle", "chassis", "", "z"],
];

function manifestYaml(wheelEpochNs) {
  const ch = CHANNELS.map(([name, file, column, quantity, , unit, scale, offset, rate, role, body, location, axis]) =>
    `  - name: ${name}\n    source: ${file}\n    column: ${column}\n    quantity: ${quantity}\n    unit: ${unit}\n` +
    (scale < 0 ? "    sign: -1\n" : "") + (offset !== 0 && unit !== "degC" ? `    offset: ${offset}\n` : "") +
    `    body: ${body}\n    location: "${location}"\n    axis: "${axis}"\n` + (rate ? `    rate_hz: ${rate}\n` : "") +
    (role ? `    bywire_role: ${role}\n` : "")).join("");
  return `# Session manifest of the interop fixture (written by make_fixture.mjs).
session_id: ${SESSION_ID}
vehicle_id: ${VEHICLE_ID}
vehicle_model: fixture
description: "a tiny made-up session for the interop self-test"
batch_period_s: 0.02
sources:
  - name: imu
    type: csv
    path: S1/imu.csv
    time: { columns: [s, ns] }
  - name: wheel
    type: csv
    path: S1/wheel.csv
    time: { columns: [t_us], unit: us, epoch_ns: ${wheelEpochNs} }
  - name: cmd
    type: csv
    path: S1/cmd.csv
    time: { columns: [s, ns] }
channels:
${ch}`;
}

function writeCsv(file, table) {
  fs.mkdirSync(path.dirname(file), { recursive: true });
  fs.writeFileSync(file, [table.header.join(","), ...table.rows.map((r) => r.cells.join(","))].join("\n") + "\n");
}

function header(seq, t) { return { session_id: SESSION_ID, sequence_number: BigInt(seq), source_time_ns: t }; }

// Example messages of the topics the checker only decodes.
function otherTopics(t0) {
  const nv = (name, value, unit) => ({ name, value, std_dev: Number.NaN, unit });
  return [
    ["twin/state", { vehicle_id: VEHICLE_ID, model: "f1tenth.yaml", filter: "ukf",
      coordinate_names: ["x", "y", "yaw"], q: new Float64Array([1, 2, 0.5]), qd: new Float64Array([1.4, 0, 0.1]),
      q_std: new Float64Array([0.01, 0.01, 0.002]), qd_std: new Float64Array(0), outputs: [nv("sideslip", 0.01, "rad")],
      real_time_factor: 12.5, latency_ms: 0.8 }],
    ["twin/innovation", { vehicle_id: VEHICLE_ID, readings: [
      { sensor: "gz", channel_id: 1, measured: 0.1, predicted: 0.09, innovation: 0.01, innovation_std: 0.02, nis: 0.25, rejected: false },
      { sensor: "ax", channel_id: 2, measured: -1.5, predicted: 2.5, innovation: -4, innovation_std: 0.5, nis: 64, rejected: true }],
      nis: 0.25, dof: 1 }],
    ["twin/terrain/mesh", { vehicle_id: "", tile_x: -1, tile_y: 2, map_id: "track", frame: "map", origin_x: -10,
      origin_y: 20, origin_z: 0.5, tile_size_m: 10, tile_count: 4, vertices: new Float32Array([0, 0, 0, 1, 0, 0, 0, 1, 0.25]),
      triangles: new Uint32Array([0, 1, 2]), friction: new Float32Array([0.9]) }],
    ["twin/terrain/octomap", { vehicle_id: "", chunk_index: 0, map_id: "track", frame: "map", resolution_m: 0.05,
      binary: true, chunk_count: 1, total_size: 5n, data: new Uint8Array([1, 2, 3, 4, 5]) }],
    ["twin/metrics/comfort", { vehicle_id: VEHICLE_ID, channel: "imu.accel.x", origin: "measured", weighting: "Wd",
      from_ns: t0, to_ns: t0 + 1000000000n, a_w: 0.3, running_rms: 0.31, mtvv: 0.5, vdv: 0.4, crest_factor: 3,
      mtvv_ratio: 1.6, vdv_ratio: 1.3, axis_factor: 1.4, vector_sum: Number.NaN, comfort_band: "not uncomfortable",
      final_summary: true, extra: [] }],
    ["twin/metrics/validation", { vehicle_id: VEHICLE_ID, channel: "imu.gyro.z", model_signal: "yaw_rate",
      from_ns: t0, to_ns: t0 + 1000000000n, samples: 44n, rmse: 0.02, nrmse: 0.05, nrmse_normaliser: "range",
      theil_u: 0.1, theil_um: 0.01, theil_us: 0.02, theil_uc: 0.97, sprague_geers_m: 0.01, sprague_geers_p: 0.02,
      sprague_geers_c: 0.022, russell_m: 0.01, russell_p: 0.02, russell_c: 0.02, correlation: 0.98,
      final_summary: false, extra: [nv("lag_s", 0.004, "s")] }],
    ["twin/discrepancy", { vehicle_id: VEHICLE_ID, residual_channel: "imu.gyro.z", effect: "tire_relaxation",
      description: "first-order lateral relaxation added", parameters: [nv("relaxation_length", 0.12, "m")],
      error_metric: "rmse", error_before: 0.05, error_after: 0.02, accepted: true }],
  ];
}

// Returns { dir, mcap, sessions, messages } with messages = what was written, per topic.
//   compression: "zstd" (default), "lz4" (needs the lz4 tool) or "none"
//   summary: false writes no summary section (no index, no statistics)
//   bywireOnSensors: also publish the by-wire channels on twin/sensors
//   filter(topic, msg, i): false drops a message before numbering (sequence stays contiguous)
//   tamper(topic, msg, i): edits a message after numbering, just before encoding
//   tamperSchema(schema): edits { name, encoding, data } before registration
//   tamperChannel(channel): edits { topic, messageEncoding, ... } before registration
//   tamperBytes(topic, bytes, i): returns the payload to write instead of the encoded bytes
export async function makeFixture(dir, opts = {}) {
  const { compression = "zstd", summary = true, bywireOnSensors = false, idlDir = DEFAULT_IDL_DIR,
    filter = () => true, tamper = () => {}, tamperSchema = () => {}, tamperChannel = () => {},
    tamperBytes = (_topic, bytes) => bytes, chunkSize = 16 * 1024 } = opts;
  fs.mkdirSync(dir, { recursive: true });
  const data = sessionData();
  const tables = { imu: data.imu, wheel: data.wheel, cmd: data.cmd };
  for (const [name, table] of Object.entries(tables)) writeCsv(path.join(dir, "S1", `${name}.csv`), table);
  fs.writeFileSync(path.join(dir, "fixture.yaml"), manifestYaml(data.wheelEpochNs));

  const channels = CHANNELS.map(([name, file, column, quantity, unit, sourceUnit, scale, offset, rate, role, body, location, axis], id) =>
    ({ channel_id: id, name, quantity, unit, body, location, axis, nominal_rate_hz: rate, bywire_role: role,
      source_unit: sourceUnit, scale, offset, source: `S1/${file}.csv:${column}`, file, column }));
  const value = (c, row) => c.scale * Number(row.cells[tables[c.file].header.indexOf(c.column)]) + c.offset;

  // events in the order the ingest publishes them: by due time (last sample of a batch)
  const events = [];
  for (const c of channels) {
    if (c.bywire_role !== "" && !bywireOnSensors) continue;
    const rows = tables[c.file].rows;
    const uniform = c.nominal_rate_hz === 25600;
    let first = 0;
    while (first < rows.length) {
      let last = first;
      while (last + 1 < rows.length && rows[last + 1].t - rows[first].t < BATCH_NS && last + 1 - first < 4096) last++;
      const slice = rows.slice(first, last + 1);
      events.push({ due: rows[last].t, topic: "twin/sensors", msg: {
        vehicle_id: VEHICLE_ID, header: header(0, rows[first].t), channel_id: c.channel_id,
        first_sample_index: BigInt(first), first_time_ns: rows[first].t, sample_period_ps: uniform ? WHEEL_PERIOD_PS : 0n,
        sample_times_ns: uniform ? new BigInt64Array(0) : new BigInt64Array(slice.map((r) => r.t)),
        values: new Float64Array(slice.map((r) => value(c, r))) } });
      first = last + 1;
    }
  }
  const speed = channels.find((c) => c.bywire_role === "speed_command");
  const steer = channels.find((c) => c.bywire_role === "steering_angle");
  for (const row of data.cmd.rows) {
    events.push({ due: row.t, topic: "twin/bywire", msg: { vehicle_id: VEHICLE_ID, header: header(0, row.t), present: 1 | 8,
      steering_angle_rad: value(steer, row), throttle: 0, brake_pressure_pa: 0, speed_command_mps: value(speed, row) } });
  }
  events.sort((a, b) => (a.due < b.due ? -1 : a.due > b.due ? 1 : 0));
  const end = events.at(-1).due;
  const catalog = { vehicle_id: VEHICLE_ID, header: header(0, START_NS), vehicle_model: "fixture",
    description: "interop fixture: three CSV files, six channels",
    channels: channels.map(({ file, column, ...c }) => c) };
  const all = [{ due: START_NS, topic: "twin/catalog", msg: catalog }, ...events];
  for (const [topic, msg] of otherTopics(START_NS)) all.push({ due: end, topic, msg: { ...msg, header: header(0, end) } });
  for (const [i, service] of ["twin-ingest", "twin-record", "twin-ingest", "twin-record"].entries()) {
    all.push({ due: end + BigInt(i), topic: "twin/health", msg: { vehicle_id: VEHICLE_ID, service, header: header(0, end),
      host: "bench", pid: 4242 + (i % 2), status: i < 2 ? 1 : 3, uptime_s: 1 + i, real_time_factor: Number.NaN,
      counters: [{ topic: "twin/sensors", samples: 100n, missing: 0n, rejected: 0n }],
      message: i === 3 ? "finished" : "" } });
  }

  // numbering: per topic and vehicle, per service on twin/health
  const kept = []; const perTopic = new Map(); const seqs = new Map();
  for (const ev of all) {
    const i = perTopic.get(ev.topic) ?? 0;
    perTopic.set(ev.topic, i + 1);
    if (!filter(ev.topic, ev.msg, i)) continue;
    const key = ev.topic === "twin/health" ? `${ev.topic}/${ev.msg.service}` : ev.topic;
    const n = (seqs.get(key) ?? 0) + 1;
    seqs.set(key, n);
    ev.msg.header.sequence_number = BigInt(n);
    ev.index = i;
    kept.push(ev);
  }

  const buffer = new TempBuffer();
  const compressChunk = compression === "zstd" ? zstdCompressChunk() : compression === "lz4" ? lz4CompressChunk : undefined;
  const writer = new McapWriter({
    writable: buffer, chunkSize, compressChunk,
    ...(summary ? {} : { useStatistics: false, useSummaryOffsets: false, useChunkIndex: false, useMessageIndex: false,
      repeatSchemas: false, repeatChannels: false, useAttachmentIndex: false, useMetadataIndex: false }),
  });
  await writer.start({ profile: "", library: "twin interop fixture (@mcap/core)" });
  const channelIds = new Map(); const writers = new Map();
  for (const topic of TOPIC_TYPES.keys()) {
    const type = TOPIC_TYPES.get(topic);
    const ref = idlTextForType(idlDir, type);
    const schema = { name: type, encoding: "omgidl", data: new TextEncoder().encode(ref.text) };
    writers.set(topic, new MessageWriter(type, parseIDL(ref.text)));
    tamperSchema(schema);
    const schemaId = await writer.registerSchema(schema);
    const channel = { topic, messageEncoding: "cdr", schemaId, metadata: new Map() };
    tamperChannel(channel);
    channelIds.set(topic, await writer.registerChannel(channel));
  }
  let logTime = 0n; let seq = 0;
  const written = new Map();
  for (const ev of kept) {
    tamper(ev.topic, ev.msg, ev.index);
    logTime = ev.due + 1000000n > logTime ? ev.due + 1000000n : logTime; // received 1 ms later
    const bytes = tamperBytes(ev.topic, writers.get(ev.topic).writeMessage(ev.msg), ev.index);
    await writer.addMessage({ channelId: channelIds.get(ev.topic), sequence: ++seq, logTime, publishTime: ev.due, data: bytes });
    if (!written.has(ev.topic)) written.set(ev.topic, []);
    written.get(ev.topic).push(ev.msg);
  }
  await writer.end();
  const mcap = path.join(dir, "fixture.mcap");
  fs.writeFileSync(mcap, buffer.get());
  return { dir, mcap, sessions: dir, manifest: path.join(dir, "fixture.yaml"), messages: written };
}

async function main(argv) {
  let dir; let compression = "zstd";
  for (let i = 0; i < argv.length; i++) {
    if (argv[i] === "--compression") compression = argv[++i];
    else dir = argv[i];
  }
  if (!dir || !["zstd", "lz4", "none"].includes(compression)) {
    process.stderr.write("usage: node make_fixture.mjs OUT_DIR [--compression zstd|lz4|none]\n");
    return 2;
  }
  const f = await makeFixture(dir, { compression });
  process.stdout.write(`wrote ${f.mcap} (${fs.statSync(f.mcap).size} bytes) and its sources in ${dir}\n` +
    `check it: node ${path.relative(process.cwd(), fileURLToPath(new URL("./check_mcap.mjs", import.meta.url)))} ${f.mcap} ${f.sessions}\n`);
  return 0;
}

if (process.argv[1] && path.resolve(process.argv[1]) === fileURLToPath(import.meta.url)) {
  process.exitCode = await main(process.argv.slice(2));
}

