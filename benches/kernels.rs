//! `cargo bench --bench kernels --features kernel-comparison`: the
//! cascade's dense QR kernels against nalgebra's and faer's, at the sizes
//! the cascade factors. The factor is `(A Z)ᵀ`, `freedom × rows`
//! column-major, for x of 60 unknowns (36 joint accelerations, 24 contact
//! forces). A plain harness: every figure is the
//! median of many repetitions, printed as a table.
//!
//! The repetitions of all contenders are interleaved in rounds. Every
//! repetition copies the input into the contender's work buffer
//! inside the timed region (nalgebra's decompositions consume their matrix,
//! so for them that copy is a clone). Before timing, a check compares each
//! contender's |diag R| with an unpivoted QR of the input taken in that
//! contender's column order, and each Q₂ with the factor's columns: it
//! guards the comparison, it is not a test.

use std::hint::black_box;
use std::time::{Duration, Instant};

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::householder;
use faer::linalg::qr::{col_pivoting, no_pivoting};
use faer::{Conj, MatMut, MatRef, Par};
use nalgebra::{DMatrix, Dyn};
use stepstack::hqp::bench_kernels::{self as kernels, QrBuffers};

const WARM_UP: usize = 2_000;
const REPETITIONS: usize = 20_000;
const ROUNDS: usize = 20;
const ROUND_WARM_UP: usize = 50;
/// The joint accelerations: the contact rows end there.
const JOINTS: usize = 36;
const UNKNOWNS: usize = 60;
/// The cascade's default `rank_tolerance`, relative to the largest row.
const RANK_TOLERANCE: f64 = 1e-9;
const AGREEMENT: f64 = 1e-9;

/// One column of the factor (one row of `A Z`).
#[derive(Clone, Copy)]
enum Column {
    /// Pseudo-random over coordinates `0..end`, zero beyond.
    Dense(usize),
    /// The unit vector of one coordinate.
    Unit(usize),
}

struct Case {
    name: &'static str,
    rows: usize,
    columns: usize,
    /// Column-major `rows × columns`.
    data: Vec<f64>,
    threshold: f64,
    null_space: bool,
}

impl Case {
    fn new(name: &'static str, rows: usize, columns: &[Column], null_space: bool, seed: u64) -> Case {
        let mut random = Lcg(seed);
        let mut data = vec![0.0; rows * columns.len()];
        for (column, kind) in data.chunks_exact_mut(rows).zip(columns) {
            match *kind {
                Column::Dense(end) => column[..end].iter_mut().for_each(|v| *v = random.next()),
                Column::Unit(index) => column[index] = 1.0,
            }
        }
        let largest = data.chunks_exact(rows).map(norm).fold(0.0, f64::max);
        let threshold = RANK_TOLERANCE * largest;
        Case { name, rows, columns: columns.len(), data, threshold, null_space }
    }

    fn matrix(&self) -> DMatrix<f64> {
        DMatrix::from_column_slice(self.rows, self.columns, &self.data)
    }

    fn size(&self) -> usize {
        self.rows.min(self.columns)
    }
}

fn norm(values: &[f64]) -> f64 {
    values.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// A 64-bit linear congruential generator (Knuth's MMIX constants):
/// the same matrices on every run, without a random-number crate.
struct Lcg(u64);

impl Lcg {
    /// Uniform in [−1, 1).
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

fn cases() -> Vec<Case> {
    use Column::{Dense, Unit};
    let repeat = |column, count| vec![column; count];
    let double = [repeat(Dense(JOINTS), 12), repeat(Dense(UNKNOWNS), 6)].concat();
    let lifted_foot = (UNKNOWNS - 12..UNKNOWNS).map(Unit).collect();
    let single = [repeat(Dense(JOINTS), 6), repeat(Dense(UNKNOWNS), 6), lifted_foot].concat();
    vec![
        Case::new("hard, 2 feet", UNKNOWNS, &double, true, 1),
        Case::new("hard, 1 foot", UNKNOWNS, &single, true, 2),
        Case::new("CoM", 42, &repeat(Dense(42), 3), false, 3),
        Case::new("posture", 33, &repeat(Dense(33), 30), true, 4),
    ]
}

#[derive(Clone, Copy, PartialEq)]
enum Pivoting {
    /// stepstack's: groups of increasing support, largest norm first.
    Grouped,
    /// Largest remaining column (nalgebra: the column of the largest entry).
    Largest,
    None,
}

#[derive(Clone, Copy, PartialEq)]
enum Output {
    Factor,
    /// nalgebra's `q()`: the thin Q₁, allocated.
    ThinQ,
    NullSpace,
}

#[derive(Clone, Copy)]
enum Library {
    Stepstack,
    Nalgebra,
    Faer,
}

struct Contender {
    label: &'static str,
    library: Library,
    pivoting: Pivoting,
    output: Output,
}

const fn contender(label: &'static str, library: Library, pivoting: Pivoting, output: Output) -> Contender {
    Contender { label, library, pivoting, output }
}

const CONTENDERS: &[Contender] = {
    use Library::*;
    use Output::*;
    use Pivoting::{Grouped, Largest, None as Unpivoted};
    &[
        contender("stepstack pivoted_qr (grouped)", Stepstack, Grouped, Factor),
        contender("  + null_space_of_reflectors (Q2)", Stepstack, Grouped, NullSpace),
        contender("stepstack householder_qr, pivoting", Stepstack, Largest, Factor),
        contender("stepstack householder_qr, no pivoting", Stepstack, Unpivoted, Factor),
        contender("nalgebra ColPivQR [a]", Nalgebra, Largest, Factor),
        contender("  + q(), thin Q1 [b]", Nalgebra, Largest, ThinQ),
        contender("  + q_tr_mul(I), Q2 [c]", Nalgebra, Largest, NullSpace),
        contender("nalgebra QR [a]", Nalgebra, Unpivoted, Factor),
        contender("  + q(), thin Q1 [b]", Nalgebra, Unpivoted, ThinQ),
        contender("  + q_tr_mul(I), Q2 [c]", Nalgebra, Unpivoted, NullSpace),
        contender("faer col_pivoting", Faer, Largest, Factor),
        contender("  + Q2", Faer, Largest, NullSpace),
        contender("faer no_pivoting", Faer, Unpivoted, Factor),
        contender("  + Q2", Faer, Unpivoted, NullSpace),
    ]
};

/// What the check reads off a factorisation.
struct Factored {
    diagonal: Vec<f64>,
    /// `order[j]`: the input column now at position j.
    order: Vec<usize>,
    /// `rows × (rows − rank)`.
    null_space: Option<DMatrix<f64>>,
}

trait Kernel {
    /// One repetition: copy the input in, factor, form what is asked.
    fn run(&mut self);
    fn factored(&self) -> Factored;
}

fn kernel<'a>(contender: &Contender, case: &'a Case) -> Box<dyn Kernel + 'a> {
    let (pivoting, output) = (contender.pivoting, contender.output);
    match contender.library {
        Library::Stepstack => Box::new(Stepstack::new(case, pivoting, output)),
        Library::Nalgebra => Box::new(Nalgebra::new(case, pivoting, output)),
        Library::Faer => Box::new(Faer::new(case, pivoting, output)),
    }
}

fn applies(contender: &Contender, case: &Case) -> bool {
    contender.output == Output::Factor || case.null_space
}

struct Stepstack<'a> {
    case: &'a Case,
    pivoting: Pivoting,
    output: Output,
    work: Vec<f64>,
    buffers: QrBuffers,
    rank: usize,
}

impl<'a> Stepstack<'a> {
    fn new(case: &'a Case, pivoting: Pivoting, output: Output) -> Self {
        let buffers = QrBuffers::new(case.rows, case.columns);
        Stepstack { case, pivoting, output, work: case.data.clone(), buffers, rank: 0 }
    }
}

impl Kernel for Stepstack<'_> {
    fn run(&mut self) {
        let Case { rows: m, columns: n, threshold, .. } = *self.case;
        self.work.copy_from_slice(&self.case.data);
        let (work, buffers) = (&mut self.work, &mut self.buffers);
        self.rank = match self.pivoting {
            Pivoting::Grouped => kernels::pivoted_qr(work, m, m, n, threshold, buffers),
            Pivoting::Largest => kernels::householder_qr(work, m, m, n, true, threshold, buffers),
            Pivoting::None => kernels::householder_qr(work, m, m, n, false, 0.0, buffers),
        };
        if self.output == Output::NullSpace {
            kernels::null_space_of_reflectors(work, m, self.rank, m, buffers);
        }
        black_box((&self.work, &self.buffers.null_space));
    }

    fn factored(&self) -> Factored {
        let (m, rank) = (self.case.rows, self.rank);
        let kept = m - rank;
        let null_space = &self.buffers.null_space[..m * kept];
        Factored {
            diagonal: (0..rank).map(|i| self.work[i + i * m].abs()).collect(),
            order: self.buffers.permutation[..self.case.columns].to_vec(),
            null_space: (self.output == Output::NullSpace).then(|| DMatrix::from_row_slice(m, kept, null_space)),
        }
    }
}

enum Decomposition {
    Pivoted(nalgebra::linalg::ColPivQR<f64, Dyn, Dyn>),
    Plain(nalgebra::linalg::QR<f64, Dyn, Dyn>),
}

impl Decomposition {
    fn q(&self) -> DMatrix<f64> {
        match self {
            Decomposition::Pivoted(qr) => qr.q(),
            Decomposition::Plain(qr) => qr.q(),
        }
    }

    fn q_tr_mul(&self, target: &mut DMatrix<f64>) {
        match self {
            Decomposition::Pivoted(qr) => qr.q_tr_mul(target),
            Decomposition::Plain(qr) => qr.q_tr_mul(target),
        }
    }

    fn diagonal(&self) -> Vec<f64> {
        let r = match self {
            Decomposition::Pivoted(qr) => qr.r(),
            Decomposition::Plain(qr) => qr.r(),
        };
        r.diagonal().iter().map(|v| v.abs()).collect()
    }

    fn order(&self, columns: usize) -> Vec<usize> {
        let mut order = DMatrix::from_fn(1, columns, |_, j| j);
        if let Decomposition::Pivoted(qr) = self {
            qr.p().permute_columns(&mut order);
        }
        order.iter().copied().collect()
    }
}

struct Nalgebra<'a> {
    case: &'a Case,
    pivoting: Pivoting,
    output: Output,
    input: DMatrix<f64>,
    /// Qᵀ applied to the identity: its trailing rows are Q₂ᵀ.
    full: DMatrix<f64>,
    decomposition: Option<Decomposition>,
}

impl<'a> Nalgebra<'a> {
    fn new(case: &'a Case, pivoting: Pivoting, output: Output) -> Self {
        let full = DMatrix::identity(case.rows, case.rows);
        Nalgebra { case, pivoting, output, input: case.matrix(), full, decomposition: None }
    }
}

impl Kernel for Nalgebra<'_> {
    fn run(&mut self) {
        let matrix = self.input.clone();
        let decomposition = match self.pivoting {
            Pivoting::None => Decomposition::Plain(matrix.qr()),
            _ => Decomposition::Pivoted(matrix.col_piv_qr()),
        };
        match self.output {
            Output::Factor => {}
            Output::ThinQ => drop(black_box(decomposition.q())),
            Output::NullSpace => {
                self.full.fill_with_identity();
                decomposition.q_tr_mul(&mut self.full);
            }
        }
        self.decomposition = Some(black_box(decomposition));
    }

    fn factored(&self) -> Factored {
        let decomposition = self.decomposition.as_ref().expect("run first");
        let (m, rank) = (self.case.rows, self.case.size());
        let null_space = self.full.rows(rank, m - rank).transpose();
        Factored {
            diagonal: decomposition.diagonal(),
            order: decomposition.order(self.case.columns),
            null_space: (self.output == Output::NullSpace).then_some(null_space),
        }
    }
}

struct Faer<'a> {
    case: &'a Case,
    pivoting: Pivoting,
    output: Output,
    work: Vec<f64>,
    block: usize,
    /// The block Householder factors, `block × size` column-major.
    coefficients: Vec<f64>,
    permutation: Vec<usize>,
    inverse: Vec<usize>,
    /// Q₂, `rows × (rows − size)` column-major.
    null_space: Vec<f64>,
    scratch: MemBuffer,
}

impl<'a> Faer<'a> {
    fn new(case: &'a Case, pivoting: Pivoting, output: Output) -> Self {
        let (m, n, size) = (case.rows, case.columns, case.size());
        let block = no_pivoting::factor::recommended_block_size::<f64>(m, n);
        let scratch = StackReq::any_of(&[
            col_pivoting::factor::qr_in_place_scratch::<usize, f64>(m, n, block, Par::Seq, Default::default()),
            no_pivoting::factor::qr_in_place_scratch::<f64>(m, n, block, Par::Seq, Default::default()),
            householder::apply_block_householder_sequence_on_the_left_in_place_scratch::<f64>(m, block, m - size),
        ]);
        Faer {
            case,
            pivoting,
            output,
            work: case.data.clone(),
            block,
            coefficients: vec![0.0; block * size],
            permutation: (0..n).collect(),
            inverse: vec![0; n],
            null_space: vec![0.0; m * (m - size)],
            scratch: MemBuffer::new(scratch),
        }
    }

    fn factor(&mut self) {
        let (m, n, size) = (self.case.rows, self.case.columns, self.case.size());
        let a = MatMut::from_column_major_slice_mut(&mut self.work, m, n);
        let h = MatMut::from_column_major_slice_mut(&mut self.coefficients, self.block, size);
        let stack = MemStack::new(&mut self.scratch);
        if self.pivoting == Pivoting::None {
            no_pivoting::factor::qr_in_place(a, h, Par::Seq, stack, Default::default());
        } else {
            let (permutation, inverse) = (&mut self.permutation, &mut self.inverse);
            col_pivoting::factor::qr_in_place(a, h, permutation, inverse, Par::Seq, stack, Default::default());
        }
    }

    /// Q [0; I] through the blocked reflectors.
    fn form_null_space(&mut self) {
        let (m, n, size) = (self.case.rows, self.case.columns, self.case.size());
        let kept = m - size;
        self.null_space.fill(0.0);
        for k in 0..kept {
            self.null_space[size + k + k * m] = 1.0;
        }
        let a = MatRef::from_column_major_slice(&self.work, m, n);
        let h = MatRef::from_column_major_slice(&self.coefficients, self.block, size);
        let target = MatMut::from_column_major_slice_mut(&mut self.null_space, m, kept);
        let stack = MemStack::new(&mut self.scratch);
        householder::apply_block_householder_sequence_on_the_left_in_place_with_conj(a, h, Conj::No, target, Par::Seq, stack);
    }
}

impl Kernel for Faer<'_> {
    fn run(&mut self) {
        self.work.copy_from_slice(&self.case.data);
        self.factor();
        if self.output == Output::NullSpace {
            self.form_null_space();
        }
        black_box((&self.work, &self.null_space));
    }

    fn factored(&self) -> Factored {
        let (m, n, size) = (self.case.rows, self.case.columns, self.case.size());
        let order = if self.pivoting == Pivoting::None { (0..n).collect() } else { self.permutation.clone() };
        let null_space = DMatrix::from_column_slice(m, m - size, &self.null_space);
        Factored {
            diagonal: (0..size).map(|i| self.work[i + i * m].abs()).collect(),
            order,
            null_space: (self.output == Output::NullSpace).then_some(null_space),
        }
    }
}

/// The worst deviation of one contender's result: the relative one of
/// |diag R| from nalgebra's unpivoted QR of the input in the contender's
/// column order, and that of Q₂ from orthonormality and from the
/// orthogonal complement of the factor's columns.
fn deviation(case: &Case, factored: &Factored) -> f64 {
    let input = case.matrix();
    if factored.diagonal.len() != case.size() {
        return f64::INFINITY;
    }
    let reordered = DMatrix::from_fn(case.rows, case.columns, |i, j| input[(i, factored.order[j])]);
    let reference = Decomposition::Plain(reordered.qr()).diagonal();
    let diagonal = reference
        .iter()
        .zip(&factored.diagonal)
        .map(|(r, d)| (r - d).abs() / r)
        .fold(0.0, f64::max);
    let null_space = factored.null_space.as_ref().map_or(0.0, |q2| {
        let kept = q2.ncols();
        let orthonormal = (q2.transpose() * q2 - DMatrix::identity(kept, kept)).amax();
        let complement = (input.transpose() * q2).amax() / input.amax();
        orthonormal.max(complement)
    });
    diagonal.max(null_space)
}

/// One kernel's samples; each round starts with a short untimed warm-up,
/// since the kernels timed before it have left their data in the caches.
struct Timed<'a> {
    kernel: Box<dyn Kernel + 'a>,
    samples: Vec<Duration>,
}

impl Timed<'_> {
    fn round(&mut self, repetitions: usize) {
        for _ in 0..ROUND_WARM_UP {
            self.kernel.run();
        }
        for _ in 0..repetitions {
            let start = Instant::now();
            self.kernel.run();
            self.samples.push(start.elapsed());
        }
    }

    fn median_micros(mut self) -> f64 {
        self.samples.sort();
        self.samples[self.samples.len() / 2].as_secs_f64() * 1e6
    }
}

/// Medians of every applicable (contender, case), `None` where none
/// applies. The rounds interleave the kernels, so that a slow stretch of a
/// shared machine falls on all of them alike.
fn measure(cases: &[Case]) -> Vec<Vec<Option<f64>>> {
    let mut timed: Vec<Vec<Option<Timed>>> = CONTENDERS
        .iter()
        .map(|contender| {
            let timed = |case| Timed { kernel: kernel(contender, case), samples: Vec::with_capacity(REPETITIONS) };
            cases.iter().map(|case| applies(contender, case).then(|| timed(case))).collect()
        })
        .collect();
    for entry in timed.iter_mut().flatten().flatten() {
        entry.round(WARM_UP);
        entry.samples.clear();
    }
    for _ in 0..ROUNDS {
        for entry in timed.iter_mut().flatten().flatten() {
            entry.round(REPETITIONS / ROUNDS);
        }
    }
    timed
        .into_iter()
        .map(|row| row.into_iter().map(|entry| entry.map(Timed::median_micros)).collect())
        .collect()
}

/// Runs every applicable contender once and reports the worst deviation.
fn check(cases: &[Case]) {
    let mut worst: f64 = 0.0;
    let mut failures = Vec::new();
    for case in cases {
        for contender in CONTENDERS.iter().filter(|c| applies(c, case)) {
            let mut kernel = kernel(contender, case);
            kernel.run();
            let deviation = deviation(case, &kernel.factored());
            if deviation.is_nan() || deviation > AGREEMENT {
                failures.push(format!("{} / {}: {deviation:.1e}", case.name, contender.label.trim()));
            }
            worst = worst.max(deviation);
        }
    }
    if failures.is_empty() {
        println!("check: every contender's |diag R| equals the unpivoted QR of the input in its column order,");
        println!("       every Q2 is orthonormal and orthogonal to the factor's columns (worst {worst:.1e} ≤ {AGREEMENT:.0e})");
    } else {
        let banner = "!".repeat(72);
        println!("{banner}\nMISMATCH: the contenders do not compute the same factorisation (> {AGREEMENT:.0e}):");
        failures.iter().for_each(|failure| println!("  {failure}"));
        println!("{banner}");
    }
}

fn print_table(cases: &[Case], medians: &[Vec<Option<f64>>]) {
    print!("{:<40}", "");
    cases.iter().for_each(|case| print!("{:>14}", case.name));
    print!("\n{:<40}", "µs (median)");
    cases.iter().for_each(|case| print!("{:>14}", format!("{}×{}", case.rows, case.columns)));
    println!();
    for (contender, row) in CONTENDERS.iter().zip(medians) {
        print!("{:<40}", contender.label);
        for median in row {
            let cell = median.map_or("—".to_string(), |micros| format!("{micros:.2}"));
            print!("{cell:>14}");
        }
        println!();
    }
}

fn main() {
    let cases = cases();
    println!("dense QR kernels at the cascade's sizes (freedom × rows), release build, one thread;");
    println!("median of {REPETITIONS} repetitions in {ROUNDS} interleaved rounds, after {WARM_UP} warm-up ones;");
    println!("each repetition copies the input into the work buffer inside the timed region");
    check(&cases);
    println!();
    print_table(&cases, &measure(&cases));
    println!();
    println!("[a] allocates: the input is cloned (the decomposition consumes it) and the decomposition allocates its own vectors");
    println!("[b] q() allocates and forms the thin Q1 (rows × rank, the range of the factor), not Q2");
    println!("[c] Q2 through the public API: Qᵀ applied to a preallocated identity (rows × rows); its trailing rows are Q2ᵀ");
    println!("Q2 of stepstack and faer: rows × (rows − rank) from [0; I]; stepstack's reflectors stop at each column's support");
}
