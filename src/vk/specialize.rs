//! Host-side specialization of a kernel's SPIR-V: the code a set of specialization constants can
//! never run is taken out before the driver sees the module.
//!
//! The kernels choose their paths with specialization constants: the scene's object kinds, the
//! accelerator of each level, the path of each array, the film. A driver folds those too, but
//! only after it has translated and inlined the whole module. On lavapipe that costs about 0.85 s
//! of NIR passes for `closest_hit` in every process, Mesa's shader cache notwithstanding (the
//! cache keys the LLVM code by the NIR that comes out), for a module of which a scene of spheres
//! runs a tenth.
//!
//! The pass here evaluates the constants with the values the pipeline is created with, follows
//! them through the scalar integer and boolean arithmetic of the functions, turns each selection
//! whose condition is then known into a branch to the side taken, and deletes the blocks that
//! are no longer reachable (spirv-opt's dead-branch elimination, restricted to what the kernels
//! need). The specialization constants stay in the module and the pipeline still receives their
//! values, so the specialized kernel computes exactly what the whole one computes.
//!
//! Structured control flow stays valid:
//! - A selection on a known condition loses its `OpSelectionMerge` and ends in `OpBranch` to the
//!   taken side. Only selections (no loop headers, no switches) are rewritten: a selection's
//!   construct can only be left through its merge block, so the side taken needs no merge.
//! - Edges are only removed, never added, so a reachable block's dominators stay reachable and
//!   every use keeps its definition; only `OpPhi` entries from deleted predecessors go.
//! - The merge block and continue target of a surviving loop or selection are kept even when no
//!   longer reachable, as `OpUnreachable` or a branch back to the loop header (the forms the
//!   SPIR-V specification gives for them), with undefined values in the header's `OpPhi`s.
//!
//! Last, the ids left are renumbered densely: a driver's work per module grows with the id bound
//! as well as with the code.

use std::collections::{HashMap, HashSet};

use rspirv::binary::Assemble;
use rspirv::dr::{self, Instruction, Operand};
use rspirv::spirv::{Decoration, Op, Word};

/// What [`specialize`] did to one module.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Specialized {
    /// Selections whose condition the constants decide, now branches to the side taken.
    pub folded_branches: usize,
    /// Blocks before and after.
    pub blocks: [usize; 2],
    /// Words of the module before and after.
    pub words: [usize; 2],
}

/// The module `spirv` with the code unreachable under the specialization constants `constants`
/// (`(SpecId, value)`; a bool constant is true for any nonzero value, a constant not listed
/// keeps its default) removed. Errors name what in the module could not be read.
pub fn specialize(
    spirv: &[u32],
    constants: &[(u32, u32)],
) -> Result<(Vec<u32>, Specialized), String> {
    let mut module = dr::load_words(spirv).map_err(|e| format!("cannot parse SPIR-V: {e}"))?;
    let mut known = Constants::of_globals(&module, constants);
    let mut stats = Specialized {
        words: [spirv.len(), 0],
        ..Specialized::default()
    };
    let mut deleted = HashSet::new();
    let bound = module
        .header
        .as_ref()
        .ok_or("SPIR-V without a header")?
        .bound;
    let mut undefs = Undefs {
        by_type: HashMap::new(),
        next: bound,
    };
    for function in &mut module.functions {
        stats.blocks[0] += function.blocks.len();
        // Pruning leaves OpPhis fewer entries, which may decide more conditions: repeat until
        // no branch folds.
        loop {
            known.learn_function(function);
            let folded = fold_branches(function, &known);
            if folded == 0 {
                break;
            }
            stats.folded_branches += folded;
            prune_blocks(function, &mut deleted, &mut undefs)?;
        }
        stats.blocks[1] += function.blocks.len();
    }
    // Names and decorations of deleted results would name ids no longer defined.
    let targets_deleted = |inst: &Instruction| {
        matches!(
            inst.class.opcode,
            Op::Name | Op::Decorate | Op::DecorateId | Op::DecorateString
        ) && matches!(inst.operands.first(), Some(Operand::IdRef(id)) if deleted.contains(id))
    };
    module.debug_names.retain(|i| !targets_deleted(i));
    module.annotations.retain(|i| !targets_deleted(i));
    let mut made: Vec<_> = undefs.by_type.into_iter().collect();
    made.sort_unstable_by_key(|&(_, id)| id);
    for (ty, id) in made {
        module
            .types_global_values
            .push(Instruction::new(Op::Undef, Some(ty), Some(id), vec![]));
    }
    let bound = compact_ids(&mut module);
    if let Some(header) = module.header.as_mut() {
        header.bound = bound;
    }
    let words = module.assemble();
    stats.words[1] = words.len();
    Ok((words, stats))
}

/// Renumbers the module's ids densely, in the order they first appear, and returns the new
/// bound. Drivers size their tables by the bound (Mesa's SPIR-V translator allocates and clears
/// a record per id below it), and the compiler's inlining leaves the kernels' ids in the
/// millions; after pruning, a few percent of them remain.
fn compact_ids(module: &mut dr::Module) -> Word {
    let mut renumbered: HashMap<Word, Word> = HashMap::new();
    let mut next = 1;
    for inst in module.all_inst_iter_mut() {
        let ids = inst
            .result_type
            .iter_mut()
            .chain(inst.result_id.iter_mut())
            .chain(inst.operands.iter_mut().filter_map(Operand::id_ref_any_mut));
        for id in ids {
            *id = *renumbered.entry(*id).or_insert_with(|| {
                next += 1;
                next - 1
            });
        }
    }
    next
}

/// The values of the 32-bit integer and boolean results that are known: constants, the
/// specialization constants at their given values, and what is computed from them alone.
struct Constants {
    values: HashMap<Word, u32>,
    /// Type ids of bool and of 32-bit integers (the only results evaluated).
    scalar_types: HashSet<Word>,
}

impl Constants {
    fn of_globals(module: &dr::Module, constants: &[(u32, u32)]) -> Constants {
        let spec_ids: HashMap<Word, u32> = module
            .annotations
            .iter()
            .filter(|i| i.class.opcode == Op::Decorate)
            .filter_map(|i| match i.operands.as_slice() {
                [Operand::IdRef(id), Operand::Decoration(Decoration::SpecId), Operand::LiteralBit32(spec)] => {
                    Some((*id, *spec))
                }
                _ => None,
            })
            .collect();
        let given: HashMap<u32, u32> = constants.iter().copied().collect();
        let mut known = Constants {
            values: HashMap::new(),
            scalar_types: HashSet::new(),
        };
        for inst in &module.types_global_values {
            let Some(id) = inst.result_id else { continue };
            let spec = spec_ids.get(&id).and_then(|s| given.get(s)).copied();
            let value = match (inst.class.opcode, inst.operands.as_slice()) {
                (Op::TypeBool, _) | (Op::TypeInt, [Operand::LiteralBit32(32), _]) => {
                    known.scalar_types.insert(id);
                    None
                }
                (Op::ConstantTrue, _) => Some(1),
                (Op::ConstantFalse, _) => Some(0),
                (Op::SpecConstantTrue, _) => Some(spec.map_or(1, |v| (v != 0) as u32)),
                (Op::SpecConstantFalse, _) => Some(spec.map_or(0, |v| (v != 0) as u32)),
                (Op::Constant, [Operand::LiteralBit32(v)]) => Some(*v),
                (Op::SpecConstant, [Operand::LiteralBit32(v)]) => Some(spec.unwrap_or(*v)),
                (Op::SpecConstantOp, [Operand::LiteralSpecConstantOpInteger(op), rest @ ..]) => {
                    known.evaluate(*op, inst.result_type, rest)
                }
                _ => None,
            };
            if let Some(v) = value.filter(|_| {
                inst.result_type
                    .is_some_and(|t| known.scalar_types.contains(&t))
            }) {
                known.values.insert(id, v);
            }
        }
        known
    }

    /// Learns the results of `function` that known values decide (definitions come before
    /// uses in block order; an `OpPhi` is known when all its entries are the same known value,
    /// which after pruning includes one left with a single entry).
    fn learn_function(&mut self, function: &dr::Function) {
        for inst in function.blocks.iter().flat_map(|b| &b.instructions) {
            let Some(id) = inst.result_id else { continue };
            let value = match inst.class.opcode {
                Op::Phi => self.phi(inst),
                op => self.evaluate(op, inst.result_type, &inst.operands),
            };
            if let Some(v) = value {
                self.values.insert(id, v);
            }
        }
    }

    fn phi(&self, phi: &Instruction) -> Option<u32> {
        let mut values = phi
            .operands
            .iter()
            .step_by(2)
            .map(|v| id(v).and_then(|v| self.values.get(&v)));
        let first = *values.next()??;
        values.all(|v| v == Some(&first)).then_some(first)
    }

    /// The value of `op` on `operands` when the known ones decide it and the result is a bool
    /// or a 32-bit integer: all of them, or one that decides alone (`false && x`, `true || x`,
    /// `0 & x`, the chosen side of a `Select`).
    fn evaluate(&self, op: Op, result_type: Option<Word>, operands: &[Operand]) -> Option<u32> {
        if !result_type.is_some_and(|t| self.scalar_types.contains(&t)) || operands.len() > 3 {
            return None;
        }
        let mut args = [None; 3];
        for (arg, operand) in args.iter_mut().zip(operands) {
            *arg = match operand {
                Operand::IdRef(id) => self.values.get(id).copied(),
                _ => return None,
            };
        }
        match (op, args) {
            (Op::LogicalAnd | Op::BitwiseAnd, [Some(0), _, _] | [_, Some(0), _]) => return Some(0),
            (Op::LogicalOr, [Some(a), _, _] | [_, Some(a), _]) if a != 0 => return Some(1),
            (Op::Select, [Some(c), a, b]) if operands.len() == 3 => {
                return if c != 0 { a } else { b }
            }
            _ => {}
        }
        let [a, b, c] = args;
        let (a, b, c) = match operands.len() {
            1 => (a?, 0, 0),
            2 => (a?, b?, 0),
            _ => (a?, b?, c?),
        };
        let bool = |x: bool| Some(x as u32);
        let (sa, sb) = (a as i32, b as i32);
        match (op, operands.len()) {
            (Op::CopyObject, 1) => Some(a),
            (Op::Not, 1) => Some(!a),
            (Op::SNegate, 1) => Some(a.wrapping_neg()),
            (Op::LogicalNot, 1) => bool(a == 0),
            (Op::IAdd, 2) => Some(a.wrapping_add(b)),
            (Op::ISub, 2) => Some(a.wrapping_sub(b)),
            (Op::IMul, 2) => Some(a.wrapping_mul(b)),
            (Op::UDiv, 2) => a.checked_div(b),
            (Op::UMod, 2) => a.checked_rem(b),
            (Op::ShiftRightLogical, 2) => a.checked_shr(b),
            (Op::ShiftRightArithmetic, 2) => sa.checked_shr(b).map(|v| v as u32),
            (Op::ShiftLeftLogical, 2) => a.checked_shl(b),
            (Op::BitwiseOr, 2) => Some(a | b),
            (Op::BitwiseXor, 2) => Some(a ^ b),
            (Op::BitwiseAnd, 2) => Some(a & b),
            (Op::LogicalEqual, 2) => bool((a != 0) == (b != 0)),
            (Op::LogicalNotEqual, 2) => bool((a != 0) != (b != 0)),
            (Op::LogicalOr, 2) => bool(a != 0 || b != 0),
            (Op::LogicalAnd, 2) => bool(a != 0 && b != 0),
            (Op::IEqual, 2) => bool(a == b),
            (Op::INotEqual, 2) => bool(a != b),
            (Op::UGreaterThan, 2) => bool(a > b),
            (Op::SGreaterThan, 2) => bool(sa > sb),
            (Op::UGreaterThanEqual, 2) => bool(a >= b),
            (Op::SGreaterThanEqual, 2) => bool(sa >= sb),
            (Op::ULessThan, 2) => bool(a < b),
            (Op::SLessThan, 2) => bool(sa < sb),
            (Op::ULessThanEqual, 2) => bool(a <= b),
            (Op::SLessThanEqual, 2) => bool(sa <= sb),
            (Op::Select, 3) => Some(if a != 0 { b } else { c }),
            _ => None,
        }
    }
}

fn id(operand: &Operand) -> Option<Word> {
    match operand {
        Operand::IdRef(id) => Some(*id),
        _ => None,
    }
}

/// Rewrites every selection header whose condition is known into a branch to the side taken
/// (and a conditional break or continue without a merge likewise); returns how many.
fn fold_branches(function: &mut dr::Function, known: &Constants) -> usize {
    let mut folded = 0;
    for block in &mut function.blocks {
        let n = block.instructions.len();
        let Some(term) = block.instructions.last() else {
            continue;
        };
        if term.class.opcode != Op::BranchConditional {
            continue;
        }
        let (Some(condition), Some(on_true), Some(on_false)) = (
            term.operands.first().and_then(id),
            term.operands.get(1).and_then(id),
            term.operands.get(2).and_then(id),
        ) else {
            continue;
        };
        let Some(&value) = known.values.get(&condition) else {
            continue;
        };
        let merge = n.checked_sub(2).map(|i| block.instructions[i].class.opcode);
        if merge == Some(Op::LoopMerge) {
            continue;
        }
        let taken = if value != 0 { on_true } else { on_false };
        block.instructions[n - 1] =
            Instruction::new(Op::Branch, None, None, vec![Operand::IdRef(taken)]);
        if merge == Some(Op::SelectionMerge) {
            block.instructions.remove(n - 2);
        }
        folded += 1;
    }
    folded
}

/// The undefined value of each type, made on demand with fresh ids from the module's bound.
struct Undefs {
    by_type: HashMap<Word, Word>,
    next: Word,
}

impl Undefs {
    fn of(&mut self, ty: Word) -> Word {
        let next = &mut self.next;
        *self.by_type.entry(ty).or_insert_with(|| {
            *next += 1;
            *next - 1
        })
    }
}

/// The successors of a block, from its terminator.
fn successors(block: &dr::Block) -> Vec<Word> {
    let Some(term) = block.instructions.last() else {
        return vec![];
    };
    match term.class.opcode {
        Op::Branch => term.operands.iter().take(1).filter_map(id).collect(),
        Op::BranchConditional => term
            .operands
            .iter()
            .skip(1)
            .take(2)
            .filter_map(id)
            .collect(),
        // Selector, default, then (literal, label) pairs.
        Op::Switch => term.operands.iter().skip(1).filter_map(id).collect(),
        _ => vec![],
    }
}

fn label(block: &dr::Block) -> Option<Word> {
    block.label.as_ref().and_then(|l| l.result_id)
}

/// Deletes the blocks of `function` that no path from its entry reaches, keeping the merge
/// blocks and continue targets of the constructs that stay; adds the ids it deletes to
/// `deleted`.
fn prune_blocks(
    function: &mut dr::Function,
    deleted: &mut HashSet<Word>,
    undefs: &mut Undefs,
) -> Result<(), String> {
    let index: HashMap<Word, usize> = function
        .blocks
        .iter()
        .enumerate()
        .map(|(i, b)| label(b).map(|l| (l, i)).ok_or("a block without a label"))
        .collect::<Result<_, _>>()?;
    let mut reachable = vec![false; function.blocks.len()];
    let mut stack = vec![0];
    while let Some(b) = stack.pop() {
        if b >= reachable.len() || std::mem::replace(&mut reachable[b], true) {
            continue;
        }
        for s in successors(&function.blocks[b]) {
            stack.push(
                *index
                    .get(&s)
                    .ok_or_else(|| format!("branch to %{s}, which is no block"))?,
            );
        }
    }
    // Merge blocks and continue targets (with their loop headers) of reachable headers.
    let mut merges = HashSet::new();
    let mut continues = HashMap::new();
    for (b, block) in function.blocks.iter().enumerate() {
        if !reachable[b] {
            continue;
        }
        let n = block.instructions.len();
        let Some(header) = n.checked_sub(2).map(|i| &block.instructions[i]) else {
            continue;
        };
        match header.class.opcode {
            Op::SelectionMerge => merges.extend(header.operands.first().and_then(id)),
            Op::LoopMerge => {
                merges.extend(header.operands.first().and_then(id));
                if let (Some(target), Some(header)) =
                    (header.operands.get(1).and_then(id), label(block))
                {
                    continues.insert(target, header);
                }
            }
            _ => {}
        }
    }
    let mut kept_unreachable = HashSet::new();
    let mut blocks = Vec::with_capacity(function.blocks.len());
    for (b, mut block) in std::mem::take(&mut function.blocks).into_iter().enumerate() {
        let label = label(&block).unwrap_or_default();
        if !reachable[b] {
            deleted.extend(block.instructions.iter().filter_map(|i| i.result_id));
            let terminator = if let Some(&header) = continues.get(&label) {
                Instruction::new(Op::Branch, None, None, vec![Operand::IdRef(header)])
            } else if merges.contains(&label) {
                Instruction::new(Op::Unreachable, None, None, vec![])
            } else {
                deleted.insert(label);
                continue;
            };
            block.instructions = vec![terminator];
            kept_unreachable.insert(label);
        }
        blocks.push(block);
    }
    // Each OpPhi keeps the entries of its block's remaining predecessors; those from a continue
    // target no longer reached take an undefined value.
    let mut predecessors: HashMap<Word, HashSet<Word>> = HashMap::new();
    for block in &blocks {
        for s in successors(block) {
            predecessors
                .entry(s)
                .or_default()
                .insert(label(block).unwrap_or_default());
        }
    }
    let none = HashSet::new();
    for block in &mut blocks {
        let preds = label(block)
            .and_then(|l| predecessors.get(&l))
            .unwrap_or(&none);
        for phi in block
            .instructions
            .iter_mut()
            .take_while(|i| i.class.opcode == Op::Phi)
        {
            let ty = phi.result_type.ok_or("OpPhi without a type")?;
            let mut entries = Vec::with_capacity(phi.operands.len());
            for pair in phi.operands.chunks(2) {
                let (Some(value), Some(parent)) =
                    (pair.first().and_then(id), pair.get(1).and_then(id))
                else {
                    return Err("OpPhi with an operand that is not an id".into());
                };
                if !preds.contains(&parent) {
                    continue;
                }
                let value = match kept_unreachable.contains(&parent) {
                    true => undefs.of(ty),
                    false => value,
                };
                entries.extend([Operand::IdRef(value), Operand::IdRef(parent)]);
            }
            phi.operands = entries;
        }
    }
    function.blocks = blocks;
    Ok(())
}
