//! Applications built on the line-sweep framework, one module each.

pub mod ao;
pub mod inpaint;
pub mod inside;
