//! A frozen policy in other formats: ONNX ([`onnx`]).

pub mod onnx;
