//! Scheduling: the reachable nodes in evaluation order, guards' first,
//! renumbered, with the temporaries named in order of first use.

use super::{Guard, NamedValue, NodeId, Op, Program};

/// Orders the reachable nodes (guards' first), renumbers them and names the
/// temporaries in order of first use. A name whose node nothing reaches is
/// dropped (no formula uses it).
pub(super) fn schedule(
    nodes: Vec<Op>,
    guards: Vec<Guard>,
    outputs: Vec<NodeId>,
    named: Vec<NamedValue>,
    arguments: &[String],
    rows: usize,
    cols: usize,
) -> Program {
    let mark = |roots: &[NodeId]| super::reachable(&nodes, roots);
    let guard_roots: Vec<NodeId> = guards
        .iter()
        .flat_map(|g| std::iter::once(g.magnitude).chain(g.scale))
        .collect();
    let in_guard = mark(&guard_roots);
    let in_formula = mark(&outputs);
    let mut order: Vec<NodeId> = (0..nodes.len()).filter(|&i| in_guard[i]).collect();
    let guard_prefix = order.len();
    order.extend((0..nodes.len()).filter(|&i| in_formula[i] && !in_guard[i]));
    let mut new_id = vec![usize::MAX; nodes.len()];
    for (k, &old) in order.iter().enumerate() {
        new_id[old] = k;
    }
    let remap = |op: &Op| -> Op {
        match op.clone() {
            Op::Neg(a) => Op::Neg(new_id[a]),
            Op::Abs(a) => Op::Abs(new_id[a]),
            Op::Add(a, b) => Op::Add(new_id[a], new_id[b]),
            Op::Sub(a, b) => Op::Sub(new_id[a], new_id[b]),
            Op::Mul(a, b) => Op::Mul(new_id[a], new_id[b]),
            Op::Div(a, b) => Op::Div(new_id[a], new_id[b]),
            Op::Max(a, b) => Op::Max(new_id[a], new_id[b]),
            Op::Min(a, b) => Op::Min(new_id[a], new_id[b]),
            leaf => leaf,
        }
    };
    let new_nodes: Vec<Op> = order.iter().map(|&old| remap(&nodes[old])).collect();
    let mut temps = Vec::with_capacity(new_nodes.len());
    let mut next = 0usize;
    for op in &new_nodes {
        if op.is_operation() {
            temps.push(Some(format!("t{next}")));
            next += 1;
        } else {
            temps.push(None);
        }
    }
    Program {
        arguments: arguments.to_vec(),
        nodes: new_nodes,
        guard_prefix,
        guards: guards
            .into_iter()
            .map(|g| Guard {
                magnitude: new_id[g.magnitude],
                scale: g.scale.map(|s| new_id[s]),
                ..g
            })
            .collect(),
        outputs: outputs.into_iter().map(|o| new_id[o]).collect(),
        rows,
        cols,
        temps,
        named: named
            .into_iter()
            .filter(|q| new_id[q.node] != usize::MAX)
            .map(|q| NamedValue {
                node: new_id[q.node],
                ..q
            })
            .collect(),
    }
}
