//! A frozen policy as an ONNX model, to inspect it (Netron) or run it elsewhere
//! (onnxruntime): the observation normalisation and the MLP, from the policy
//! file's own bytes, so the model is exactly the policy the runtime loads.
//!
//! Graph (opset 17): `obs` `[batch, 105]` → `Sub(obs_mean)` → `Div(obs_std)` →
//! per layer `Gemm(W, b, transB = 1)` (the file's `[out][in]` rows are ONNX's
//! `B` transposed) → `Elu(α = 1)` on hidden layers → `action` `[batch, 23]`,
//! the actor mean in action units (the runtime scales it by `action_scale` and
//! adds it to its `action_origin`; both are in the model's metadata).
//!
//! The protobuf is written directly (a few message types, field numbers from
//! `onnx.proto`): no code generation, no dependency.

use bk_shared::mlp::Activation;
use bk_shared::policy::{PolicyError, PolicyView};

/// Why a policy could not be exported.
#[derive(Debug, thiserror::Error)]
pub enum OnnxError {
    /// The bytes are not a valid policy file.
    #[error("not a valid policy: {0:?}")]
    Policy(PolicyError),
}

/// Opset the model declares.
pub const OPSET: u64 = 17;
/// ONNX IR version written (IR 8 goes with opset 17).
pub const IR_VERSION: u64 = 8;

/// Protobuf wire writer: varints, length-delimited fields, nested messages.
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
    fn int(&mut self, field: u32, v: u64) {
        self.key(field, 0);
        self.varint(v);
    }
    fn bytes(&mut self, field: u32, b: &[u8]) {
        self.key(field, 2);
        self.varint(b.len() as u64);
        self.0.extend_from_slice(b);
    }
    fn str(&mut self, field: u32, s: &str) {
        self.bytes(field, s.as_bytes());
    }
    fn msg(&mut self, field: u32, f: impl FnOnce(&mut Pb)) {
        let mut m = Pb::default();
        f(&mut m);
        self.bytes(field, &m.0);
    }
    fn float(&mut self, field: u32, v: f32) {
        self.key(field, 5);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
}

/// TensorProto (FLOAT, little-endian raw data).
fn tensor(g: &mut Pb, name: &str, dims: &[usize], values: impl Iterator<Item = f32>) {
    g.msg(5, |t| {
        for &d in dims {
            t.int(1, d as u64);
        }
        t.int(2, 1); // FLOAT
        t.str(8, name);
        let raw: Vec<u8> = values.flat_map(f32::to_le_bytes).collect();
        t.bytes(9, &raw);
    });
}

/// ValueInfoProto of a float `[batch, n]` tensor.
fn value_info(g: &mut Pb, field: u32, name: &str, n: usize) {
    g.msg(field, |v| {
        v.str(1, name);
        v.msg(2, |ty| {
            ty.msg(1, |tt| {
                tt.int(1, 1); // FLOAT
                tt.msg(2, |shape| {
                    shape.msg(1, |d| d.str(2, "batch"));
                    shape.msg(1, |d| d.int(1, n as u64));
                });
            });
        });
    });
}

/// NodeProto.
fn node(g: &mut Pb, op: &str, inputs: &[&str], output: &str, attrs: impl FnOnce(&mut Pb)) {
    g.msg(1, |n| {
        for i in inputs {
            n.str(1, i);
        }
        n.str(2, output);
        n.str(3, output);
        n.str(4, op);
        attrs(n);
    });
}

/// The ONNX model of a policy file (its bytes as the runtime reads them).
pub fn policy_to_onnx(policy: &[u8]) -> Result<Vec<u8>, OnnxError> {
    let view = PolicyView::parse(policy).map_err(OnnxError::Policy)?;
    let widths = view.widths();
    let n_layers = widths.len() - 1;
    let crc = u32::from_le_bytes(
        policy[policy.len() - 4..]
            .try_into()
            .expect("a parsed policy ends with its checksum"),
    );
    let mut graph = Pb::default();
    graph.str(2, "bk_policy");
    node(
        &mut graph,
        "Sub",
        &["obs", "obs_mean"],
        "obs_centered",
        |_| {},
    );
    node(
        &mut graph,
        "Div",
        &["obs_centered", "obs_std"],
        "x0",
        |_| {},
    );
    let params: Vec<f32> = view.params.iter().collect();
    let mut off = 0;
    for l in 0..n_layers {
        let (n_in, n_out) = (widths[l], widths[l + 1]);
        let (w, b) = (format!("W{l}"), format!("b{l}"));
        tensor(
            &mut graph,
            &w,
            &[n_out, n_in],
            params[off..off + n_in * n_out].iter().copied(),
        );
        tensor(
            &mut graph,
            &b,
            &[n_out],
            params[off + n_in * n_out..off + n_in * n_out + n_out]
                .iter()
                .copied(),
        );
        off += n_in * n_out + n_out;
        let x = format!("x{l}");
        let last = l + 1 == n_layers;
        let z = if last {
            "action".to_string()
        } else {
            format!("z{l}")
        };
        node(&mut graph, "Gemm", &[&x, &w, &b], &z, |n| {
            n.msg(5, |a| {
                a.str(1, "transB");
                a.int(3, 1);
                a.int(20, 2); // INT
            });
        });
        if !last {
            match view.activation {
                Activation::Elu => {
                    node(&mut graph, "Elu", &[&z], &format!("x{}", l + 1), |n| {
                        n.msg(5, |a| {
                            a.str(1, "alpha");
                            a.float(2, 1.0);
                            a.int(20, 1); // FLOAT
                        });
                    })
                }
            }
        }
    }
    tensor(&mut graph, "obs_mean", &[widths[0]], view.obs_mean.iter());
    tensor(&mut graph, "obs_std", &[widths[0]], view.obs_std.iter());
    value_info(&mut graph, 11, "obs", widths[0]);
    value_info(&mut graph, 12, "action", widths[n_layers]);

    let mut model = Pb::default();
    model.int(1, IR_VERSION);
    model.str(2, "bk-train");
    model.str(3, env!("CARGO_PKG_VERSION"));
    model.str(
        6,
        "Banana-kick policy: observation normalisation and actor MLP; output = action (actor mean)",
    );
    model.msg(7, |g| g.0.extend_from_slice(&graph.0));
    model.msg(8, |o| {
        o.str(1, "");
        o.int(2, OPSET);
    });
    let origin = format!("{:?}", view.action_origin);
    for (k, v) in [
        ("action_scale", format!("{}", view.action_scale)),
        ("action_origin", origin),
        ("policy_crc32", format!("{crc:08x}")),
        (
            "layout_hash",
            format!("{:016x}", bk_shared::layout::LAYOUT_HASH),
        ),
    ] {
        model.msg(14, |e| {
            e.str(1, k);
            e.str(2, &v);
        });
    }
    Ok(model.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn varints_and_keys_as_protobuf_writes_them() {
        let mut p = Pb::default();
        p.int(1, 300); // key 0x08, 300 = 0xAC 0x02
        p.str(2, "hi"); // key 0x12, len 2
        p.float(2, 1.0); // key 0x15, 00 00 80 3F
        assert_eq!(
            p.0,
            [
                0x08, 0xAC, 0x02, 0x12, 0x02, b'h', b'i', 0x15, 0x00, 0x00, 0x80, 0x3F
            ]
        );
    }

    #[test]
    fn refuses_bytes_that_are_not_a_policy() {
        assert!(matches!(
            policy_to_onnx(b"not a policy"),
            Err(OnnxError::Policy(_))
        ));
    }
}
