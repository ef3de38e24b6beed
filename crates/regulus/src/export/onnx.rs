//! The controller as an ONNX model (IR version 7, opset 13: every ONNX Runtime from 1.7 on
//! loads it). The protobuf is written by hand: a model needs a dozen message types whose wire
//! format has been stable since 2017, which is less code than a dependency's build.
//!
//! The graph's input `obs` is `float32 [N, obs_dim]`, N symbolic. Its output `action` is
//! `float32 [N, act_dim]` in physical units, or for a discrete policy the `int64 [N]` index,
//! with the scores beside it as `q_values` (`float32 [N, n]`). The graph holds, in order: the
//! observation normalization, each layer as `Gemm` (+ layer normalization) + activation, the
//! head (tanh, clip or argmax), the unscaling onto the action box, and for the LQR and the
//! hybrid the state read back from the observation (atan2 of each angle's sin and cos), the
//! saturated feedback and the blend; last the clip to the box and the actuator scaling.

use super::controller::{Controller, Dense, Head, Law, LinearFeedback, Network, StateFrom};
use crate::nn::Activation;

/// The IR version written (ONNX 1.7's, read by every runtime since).
pub const IR_VERSION: i64 = 7;
/// The default-domain opset written.
pub const OPSET: i64 = 13;

/// TensorProto.DataType codes.
const FLOAT: i64 = 1;
const INT64: i64 = 7;
/// AttributeProto.AttributeType codes.
const ATTR_INT: i64 = 2;
const ATTR_INTS: i64 = 7;

/// A protobuf message being encoded.
#[derive(Default)]
struct Pb(Vec<u8>);

impl Pb {
    fn varint(&mut self, mut v: u64) {
        while v >= 0x80 {
            self.0.push((v as u8) | 0x80);
            v >>= 7;
        }
        self.0.push(v as u8);
    }
    fn key(&mut self, field: u32, wire: u8) {
        self.varint(((field as u64) << 3) | wire as u64);
    }
    fn int(&mut self, field: u32, v: i64) {
        self.key(field, 0);
        self.varint(v as u64);
    }
    fn bytes(&mut self, field: u32, b: &[u8]) {
        self.key(field, 2);
        self.varint(b.len() as u64);
        self.0.extend_from_slice(b);
    }
    fn string(&mut self, field: u32, s: &str) {
        self.bytes(field, s.as_bytes());
    }
    fn message(&mut self, field: u32, m: Pb) {
        self.bytes(field, &m.0);
    }
}

/// A node attribute.
enum Attr {
    Int(&'static str, i64),
    Ints(&'static str, Vec<i64>),
}

impl Attr {
    fn encode(&self) -> Pb {
        let mut a = Pb::default();
        match self {
            Attr::Int(name, v) => {
                a.string(1, name);
                a.int(3, *v);
                a.int(20, ATTR_INT);
            }
            Attr::Ints(name, vs) => {
                a.string(1, name);
                for v in vs {
                    a.int(8, *v);
                }
                a.int(20, ATTR_INTS);
            }
        }
        a
    }
}

/// The graph under construction: nodes in order, constants as initializers.
#[derive(Default)]
struct Graph {
    nodes: Vec<Pb>,
    initializers: Vec<Pb>,
    names: usize,
}

impl Graph {
    fn fresh(&mut self, hint: &str) -> String {
        self.names += 1;
        format!("{hint}_{}", self.names)
    }

    fn tensor(&mut self, hint: &str, dims: &[i64], data_type: i64, raw: Vec<u8>) -> String {
        let name = self.fresh(hint);
        let mut t = Pb::default();
        for &d in dims {
            t.int(1, d);
        }
        t.int(2, data_type);
        t.string(8, &name);
        t.bytes(9, &raw);
        self.initializers.push(t);
        name
    }

    /// A float32 constant of shape `dims` (`[]` for a scalar).
    fn floats(&mut self, hint: &str, dims: &[i64], data: &[f32]) -> String {
        self.tensor(hint, dims, FLOAT, data.iter().flat_map(|v| v.to_le_bytes()).collect())
    }

    fn scalar(&mut self, hint: &str, v: f64) -> String {
        self.floats(hint, &[], &[v as f32])
    }

    /// A row vector `[1, n]`, broadcast over the batch.
    fn row(&mut self, hint: &str, data: &[f64]) -> String {
        let data: Vec<f32> = data.iter().map(|&v| v as f32).collect();
        self.floats(hint, &[1, data.len() as i64], &data)
    }

    fn int64s(&mut self, hint: &str, data: &[i64]) -> String {
        self.tensor(hint, &[data.len() as i64], INT64, data.iter().flat_map(|v| v.to_le_bytes()).collect())
    }

    /// Appends a node and returns the name of its (first) output.
    fn op(&mut self, op: &str, inputs: &[&str], attrs: &[Attr]) -> String {
        let out = self.fresh(&op.to_lowercase());
        self.op_into(op, inputs, attrs, &[&out]);
        out
    }

    fn op_into(&mut self, op: &str, inputs: &[&str], attrs: &[Attr], outputs: &[&str]) {
        let mut n = Pb::default();
        for i in inputs {
            n.string(1, i);
        }
        for o in outputs {
            n.string(2, o);
        }
        n.string(3, &format!("{op}_{}", self.nodes.len()));
        n.string(4, op);
        for a in attrs {
            n.message(5, a.encode());
        }
        self.nodes.push(n);
    }

    /// Columns `start..end` of a `[N, k]` tensor.
    fn columns(&mut self, x: &str, start: i64, end: i64) -> String {
        let (s, e, axes) =
            (self.int64s("start", &[start]), self.int64s("end", &[end]), self.int64s("axis", &[1]));
        self.op("Slice", &[x, &s, &e, &axes], &[])
    }

    /// `max(min(x, high), low)` with per-column bounds.
    fn clip_rows(&mut self, x: &str, low: &[f64], high: &[f64]) -> String {
        let (lo, hi) = (self.row("low", low), self.row("high", high));
        let upper = self.op("Min", &[x, &hi], &[]);
        self.op("Max", &[&upper, &lo], &[])
    }

    /// atan2(y, x) from Atan and Where (opset 13 has no Atan2), in (−π, π].
    fn atan2(&mut self, y: &str, x: &str) -> String {
        let ratio = self.op("Div", &[y, x], &[]);
        let base = self.op("Atan", &[&ratio], &[]);
        let zero = self.scalar("zero", 0.0);
        let (pi, minus_pi) =
            (self.scalar("pi", std::f64::consts::PI), self.scalar("minus_pi", -std::f64::consts::PI));
        let y_negative = self.op("Less", &[y, &zero], &[]);
        let turn = self.op("Where", &[&y_negative, &minus_pi, &pi], &[]);
        let x_negative = self.op("Less", &[x, &zero], &[]);
        let correction = self.op("Where", &[&x_negative, &turn, &zero], &[]);
        self.op("Add", &[&base, &correction], &[])
    }
}

/// Writes the network's raw outputs from `x` (`[N, inputs]`).
fn network_outputs(g: &mut Graph, net: &Network, x: &str) -> String {
    let mut x = x.to_string();
    if let Some(norm) = &net.obs_norm {
        let mean = g.row("obs_mean", &norm.mean);
        let std = g.row("obs_std", &norm.std);
        let centred = g.op("Sub", &[&x, &mean], &[]);
        let scaled = g.op("Div", &[&centred, &std], &[]);
        let (lo, hi) = (g.scalar("clip_low", -norm.clip), g.scalar("clip_high", norm.clip));
        x = g.op("Clip", &[&scaled, &lo, &hi], &[]);
    }
    for layer in &net.layers {
        x = dense(g, layer, &x);
    }
    x
}

fn dense(g: &mut Graph, layer: &Dense, x: &str) -> String {
    let w = g.floats("weight", &[layer.outputs as i64, layer.inputs as i64], &layer.weight);
    let b = g.floats("bias", &[layer.outputs as i64], &layer.bias);
    let mut y = g.op("Gemm", &[x, &w, &b], &[Attr::Int("transB", 1)]);
    if let Some(norm) = &layer.layer_norm {
        // LayerNormalization is opset 17; its definition, spelled out.
        let mean = g.op("ReduceMean", &[&y], &[Attr::Ints("axes", vec![1]), Attr::Int("keepdims", 1)]);
        let centred = g.op("Sub", &[&y, &mean], &[]);
        let square = g.op("Mul", &[&centred, &centred], &[]);
        let var = g.op("ReduceMean", &[&square], &[Attr::Ints("axes", vec![1]), Attr::Int("keepdims", 1)]);
        let eps = g.floats("eps", &[], &[norm.eps]);
        let shifted = g.op("Add", &[&var, &eps], &[]);
        let root = g.op("Sqrt", &[&shifted], &[]);
        let normed = g.op("Div", &[&centred, &root], &[]);
        let gain = g.floats("ln_gain", &[layer.outputs as i64], &norm.gain);
        let beta = g.floats("ln_bias", &[layer.outputs as i64], &norm.bias);
        let scaled = g.op("Mul", &[&normed, &gain], &[]);
        y = g.op("Add", &[&scaled, &beta], &[]);
    }
    match layer.activation {
        Activation::Relu => g.op("Relu", &[&y], &[]),
        Activation::Tanh => g.op("Tanh", &[&y], &[]),
        Activation::Identity => y,
    }
}

/// The network's continuous action in env units, `[N, m]`.
fn network_action(g: &mut Graph, c: &Controller, net: &Network, obs: &str) -> String {
    let m = c.action_map.dim() as i64;
    let raw = network_outputs(g, net, obs);
    let width = net.layers.last().map_or(0, |l| l.outputs) as i64;
    let first = if width == m { raw } else { g.columns(&raw, 0, m) };
    let unit = match net.head {
        Head::TanhMean => g.op("Tanh", &[&first], &[]),
        Head::ClippedMean => {
            let (lo, hi) = (g.scalar("minus_one", -1.0), g.scalar("one", 1.0));
            g.op("Clip", &[&first, &lo, &hi], &[])
        }
        Head::Direct | Head::Argmax { .. } => first,
    };
    let map = &c.action_map;
    let half: Vec<f64> = map.low.iter().zip(&map.high).map(|(l, h)| 0.5 * (h - l)).collect();
    let mid: Vec<f64> = map.low.iter().zip(&map.high).map(|(l, h)| 0.5 * (h + l)).collect();
    if half.iter().all(|&v| v == 1.0) && mid.iter().all(|&v| v == 0.0) {
        return unit;
    }
    let (half, mid) = (g.row("action_half_range", &half), g.row("action_mid", &mid));
    let scaled = g.op("Mul", &[&unit, &half], &[]);
    g.op("Add", &[&scaled, &mid], &[])
}

/// Column `k` of the observation, `[N, 1]`.
fn obs_column(g: &mut Graph, obs: &str, k: usize) -> String {
    g.columns(obs, k as i64, k as i64 + 1)
}

/// The state variable `i` read back from the observation, `[N, 1]`, rotated by `offset` for
/// an angle (so that the atan2 gives the wrapped angle minus the offset).
fn state_column(g: &mut Graph, c: &Controller, obs: &str, i: usize, offset: f64) -> String {
    let from = c.state_from_obs.as_ref().expect("built only where the state is recoverable");
    match from[i] {
        StateFrom::Value(k) => {
            let x = obs_column(g, obs, k);
            if offset == 0.0 {
                return x;
            }
            let o = g.scalar("x_star", offset);
            g.op("Sub", &[&x, &o], &[])
        }
        StateFrom::Angle { sin, cos } => {
            let (mut s, mut co) = (obs_column(g, obs, sin), obs_column(g, obs, cos));
            if offset != 0.0 {
                // (sin, cos) of θ − θ*: the angle difference, wrapped by atan2 itself.
                let (so, cof) = (g.scalar("sin_star", offset.sin()), g.scalar("cos_star", offset.cos()));
                let (a, b) = (g.op("Mul", &[&s, &cof], &[]), g.op("Mul", &[&co, &so], &[]));
                let (d, e) = (g.op("Mul", &[&co, &cof], &[]), g.op("Mul", &[&s, &so], &[]));
                s = g.op("Sub", &[&a, &b], &[]);
                co = g.op("Add", &[&d, &e], &[]);
            }
            g.atan2(&s, &co)
        }
    }
}

/// The LQR's action in env units, `[N, m]`.
fn lqr_action(g: &mut Graph, c: &Controller, lqr: &LinearFeedback, obs: &str) -> String {
    let n = lqr.state.len();
    let m = lqr.limits.len();
    let columns: Vec<String> = (0..n).map(|i| state_column(g, c, obs, i, lqr.state[i])).collect();
    let refs: Vec<&str> = columns.iter().map(String::as_str).collect();
    let deviation = g.op("Concat", &refs, &[Attr::Int("axis", 1)]);
    // K is m × n, row-major; MatMul wants Kᵀ (n × m).
    let kt: Vec<f32> =
        (0..n).flat_map(|i| (0..m).map(move |j| (i, j))).map(|(i, j)| lqr.k[j * n + i] as f32).collect();
    let kt = g.floats("lqr_gain_t", &[n as i64, m as i64], &kt);
    let feedback = g.op("MatMul", &[&deviation, &kt], &[]);
    let u_star = g.row("u_star", &lqr.action);
    let u = g.op("Sub", &[&u_star, &feedback], &[]);
    let minus: Vec<f64> = lqr.limits.iter().map(|l| -l).collect();
    let saturated = g.clip_rows(&u, &minus, &lqr.limits);
    let scale = g.row("actuator_limit", &c.action_map.scale);
    g.op("Div", &[&saturated, &scale], &[])
}

/// The ONNX model of `c`, serialized.
pub fn to_onnx(c: &Controller) -> Vec<u8> {
    let mut g = Graph::default();
    let obs = "obs";
    let mut outputs: Vec<(String, i64, Vec<Option<i64>>)> = Vec::new();
    let units = match &c.law {
        Law::Network(net) => match net.head {
            Head::Argmax { n, dueling } => {
                let raw = network_outputs(&mut g, net, obs);
                let q = if dueling {
                    let v = g.columns(&raw, 0, 1);
                    let a = g.columns(&raw, 1, n as i64 + 1);
                    let mean =
                        g.op("ReduceMean", &[&a], &[Attr::Ints("axes", vec![1]), Attr::Int("keepdims", 1)]);
                    let advantage = g.op("Sub", &[&a, &mean], &[]);
                    g.op("Add", &[&v, &advantage], &[])
                } else {
                    raw
                };
                g.op_into("Identity", &[&q], &[], &["q_values"]);
                g.op_into(
                    "ArgMax",
                    &[&q],
                    &[Attr::Int("axis", 1), Attr::Int("keepdims", 0), Attr::Int("select_last_index", 0)],
                    &["action"],
                );
                outputs.push(("action".into(), INT64, vec![None]));
                outputs.push(("q_values".into(), FLOAT, vec![None, Some(n as i64)]));
                None
            }
            _ => Some(network_action(&mut g, c, net, obs)),
        },
        Law::Lqr(lqr) => Some(lqr_action(&mut g, c, lqr, obs)),
        Law::Hybrid { lqr, blend, network } => {
            let near = lqr_action(&mut g, c, lqr, obs);
            let far = network_action(&mut g, c, network, obs);
            let theta = state_column(&mut g, c, obs, blend.state_index, 0.0);
            let magnitude = g.op("Abs", &[&theta], &[]);
            let mut power = magnitude.clone();
            for _ in 1..blend.power {
                power = g.op("Mul", &[&power, &magnitude], &[]);
            }
            let gain = g.scalar("minus_lf_gain", -blend.gain);
            let exponent = g.op("Mul", &[&power, &gain], &[]);
            let lf = g.op("Exp", &[&exponent], &[]);
            let one = g.scalar("one", 1.0);
            let rest = g.op("Sub", &[&one, &lf], &[]);
            let (a, b) = (g.op("Mul", &[&lf, &near], &[]), g.op("Mul", &[&rest, &far], &[]));
            Some(g.op("Add", &[&a, &b], &[]))
        }
    };
    if let Some(units) = units {
        let map = &c.action_map;
        let clipped = g.clip_rows(&units, &map.low, &map.high);
        let scaled = if map.scale.iter().all(|&s| s == 1.0) {
            clipped
        } else {
            let scale = g.row("actuator_scale", &map.scale);
            g.op("Mul", &[&clipped, &scale], &[])
        };
        if map.offset.iter().all(|&o| o == 0.0) {
            g.op_into("Identity", &[&scaled], &[], &["action"]);
        } else {
            let offset = g.row("actuator_offset", &map.offset);
            g.op_into("Add", &[&scaled, &offset], &[], &["action"]);
        }
        outputs.push(("action".into(), FLOAT, vec![None, Some(map.dim() as i64)]));
    }

    let mut graph = Pb::default();
    for node in g.nodes {
        graph.message(1, node);
    }
    graph.string(2, "regulus_controller");
    for init in g.initializers {
        graph.message(5, init);
    }
    graph.message(11, value_info("obs", FLOAT, &[None, Some(c.obs_dim() as i64)]));
    for (name, elem, dims) in &outputs {
        graph.message(12, value_info(name, *elem, dims));
    }
    graph.string(
        10,
        &format!("observation: {}; action: {}", c.obs_names.join(", "), c.action_names.join(", ")),
    );

    let mut model = Pb::default();
    model.int(1, IR_VERSION);
    model.string(2, "regulus");
    model.string(3, env!("CARGO_PKG_VERSION"));
    model.string(6, &format!("regulus controller for {}: observation -> physical action", c.env_id));
    model.message(7, graph);
    let mut opset = Pb::default();
    opset.string(1, "");
    opset.int(2, OPSET);
    model.message(8, opset);
    for (key, value) in &c.metadata {
        let mut entry = Pb::default();
        entry.string(1, key);
        entry.string(2, value);
        model.message(14, entry);
    }
    model.0
}

/// ValueInfoProto of a tensor; `None` dims are the symbolic batch `N`.
fn value_info(name: &str, elem: i64, dims: &[Option<i64>]) -> Pb {
    let mut shape = Pb::default();
    for d in dims {
        let mut dim = Pb::default();
        match d {
            Some(v) => dim.int(1, *v),
            None => dim.string(2, "N"),
        }
        shape.message(1, dim);
    }
    let mut tensor = Pb::default();
    tensor.int(1, elem);
    tensor.message(2, shape);
    let mut ty = Pb::default();
    ty.message(1, tensor);
    let mut info = Pb::default();
    info.string(1, name);
    info.message(2, ty);
    info
}
