//! `cargo bench --bench profile_step`: just steps, for `perf record` / callgrind.
//! GRANFAULT_PROFILE="l,steps,threads,variant" (default "40,2000,1,frictional");
//! GRANFAULT_PROFILE_SETTLE=steps of preparation (2000); GRANFAULT_PROFILE_REBUILDS=n: time n
//! neighbour rebuilds of the prepared packing instead of steps; GRANFAULT_PROFILE_LAMMPS=dir:
//! write the prepared packing as a LAMMPS data file + `gran/hooke/history` input running
//! `steps` steps (the script of python/granfault/lammps.py `fault_input_script`), to time
//! LAMMPS on the same system and the same (loaded) machine. GRANFAULT_PROFILE_STATE=file starts
//! from a saved state instead (a fault run's `state/<generation>.gfs`; GRANFAULT_PROFILE_SAVE=file saves the
//! prepared one and stops, so that runs to compare skip the preparation); GRANFAULT_PROFILE_SKIN sets the skin.
//! GRANFAULT_ISA=base|avx2 forces the version of the force pass (default: the engine's
//! measurement, done within the warm-up steps, which then cover the trial too);
//! GRANFAULT_PROFILE_WARM=n warm-up steps before the timed ones (300).
//! GRANFAULT_PROFILE_SORT=b renumbers the grains by columns of b × b diameters (b = 0: keeps
//! them), dropping the springs, to time what a spatial sort would be worth. Prints a fingerprint of the final state (the same bits give the same fingerprint).

mod common;

use common::{cpu_seconds, cpu_ticks, settled_fault, steal_percent, variant_of, Variant};
use granfault_core::Engine;
use std::time::Instant;

/// Renumber the grains by columns of `b` × `b` diameters (then by height), the order a spatial
/// sort would give, to time how much locality is worth; the springs are dropped (timing only).
fn sort_grains(s: &mut granfault_core::State, b: f64) {
    let ng = s.n_grains;
    let mut order: Vec<usize> = (0..ng).collect();
    if b == 0.0 {
        s.contacts.clear();
        s.forces_valid = false;
        eprintln!("grains kept in their order (springs dropped)");
        return;
    }
    let key = |i: usize| {
        let p = s.pos[i];
        ((p.x / b).floor() as i64, (p.y / b).floor() as i64, p.z)
    };
    order.sort_by(|&i, &j| key(i).partial_cmp(&key(j)).unwrap());
    fn permute<T: Copy>(v: &mut [T], order: &[usize]) {
        let old: Vec<T> = v[..order.len()].to_vec();
        for (new, &o) in order.iter().enumerate() {
            v[new] = old[o];
        }
    }
    permute(&mut s.pos, &order);
    permute(&mut s.vel, &order);
    permute(&mut s.omega, &order);
    permute(&mut s.force, &order);
    permute(&mut s.torque, &order);
    permute(&mut s.radius, &order);
    permute(&mut s.mass, &order);
    permute(&mut s.image, &order);
    s.contacts.clear();
    s.forces_valid = false;
    eprintln!("grains renumbered by columns of {b} d (springs dropped)");
}

fn main() {
    let spec = std::env::var("GRANFAULT_PROFILE").unwrap_or_else(|_| "40,2000,1,frictional".into());
    let f: Vec<&str> = spec.split(',').collect();
    let l: usize = f[0].parse().unwrap();
    let steps: u64 = f.get(1).map_or(2000, |s| s.parse().unwrap());
    let threads: usize = f.get(2).map_or(1, |s| s.parse().unwrap());
    let v = Variant::parse(f.get(3).copied().unwrap_or("frictional"));
    let settle: u64 =
        std::env::var("GRANFAULT_PROFILE_SETTLE").map_or(2000, |s| s.parse().unwrap());
    // GRANFAULT_PROFILE_STATE=file: start from a saved state (e.g. a fault run's state/<generation>.gfs)
    let mut s = match std::env::var("GRANFAULT_PROFILE_STATE") {
        Ok(path) => granfault_core::snapshot::from_bytes(&std::fs::read(path).unwrap()).unwrap(),
        Err(_) => variant_of(&settled_fault(l, settle / 200, settle / 2, threads), v),
    };
    if let Ok(b) = std::env::var("GRANFAULT_PROFILE_SORT") {
        sort_grains(
            &mut s,
            b.parse()
                .expect("GRANFAULT_PROFILE_SORT: a column side in diameters"),
        );
    }
    if let Ok(skin) = std::env::var("GRANFAULT_PROFILE_SKIN") {
        s.config.skin = skin.parse().unwrap();
    }
    let ns = s.n_spheres();
    let mut e = Engine::new(s, threads).unwrap();
    // the warm-up: GRANFAULT_PROFILE_WARM steps (300), and the instruction-set trial if one runs
    let trial = match e.isa_choice().how() {
        granfault_core::engine::IsaHow::Measuring => {
            granfault_core::engine::IsaChoice::trial_steps()
        }
        _ => 0,
    };
    let warm = std::env::var("GRANFAULT_PROFILE_WARM").map_or(300, |s| s.parse().unwrap()) + trial;
    e.steps(warm).unwrap();
    let isa = e.isa_choice();
    eprintln!(
        "instruction set {} ({}; trial ns per step {:?})",
        isa.current().name(),
        isa.how().name(),
        isa.timings()
    );
    let st = e.state();
    let zmin = st.pos[..st.n_grains]
        .iter()
        .map(|p| p.z)
        .fold(f64::INFINITY, f64::min);
    let st2 = e.stats();
    eprintln!(
        "prepared in {settle} steps, {warm} more as {}: Z {:.2} zmin {:.2} escaped {} top z {:.2} ke/grain {:.2e}",
        v.name(),
        (2 * st2.contacts_gg + st2.contacts_gb) as f64 / st.n_grains as f64,
        zmin,
        common::escaped(st),
        st.bodies[1].pos.z,
        e.kinetic_translational() / st.n_grains as f64
    );
    eprintln!(
        "stats {:?} top body contact force {:?} vel {:?} pairs {}",
        st2,
        st.bodies[1].contact_force,
        st.bodies[1].vel,
        e.n_pairs()
    );
    if let Ok(path) = std::env::var("GRANFAULT_PROFILE_SAVE") {
        std::fs::write(&path, granfault_core::snapshot::to_bytes(&e.export_state())).unwrap();
        eprintln!("prepared state saved to {path}");
        return;
    }
    if let Ok(dir) = std::env::var("GRANFAULT_PROFILE_LAMMPS") {
        write_lammps(&e, std::path::Path::new(&dir), steps);
        return;
    }
    if let Ok(n) = std::env::var("GRANFAULT_PROFILE_REBUILDS") {
        // time neighbour rebuilds alone (public NeighborList API, history carried)
        let n: usize = n.parse().unwrap();
        let st = e.state().clone();
        let inp = granfault_core::neighbor::BuildInput {
            pos: &st.pos,
            radius: &st.radius,
            n_grains: st.n_grains,
            lx: st.config.lx,
            ly: st.config.ly,
            skin: st.config.skin,
            friction: e.has_history(),
        };
        let mut nl = granfault_core::neighbor::NeighborList::default();
        let c0 = cpu_seconds();
        let t = Instant::now();
        (0..n).for_each(|_| nl.rebuild(&inp)); // serial, as in the engine
        println!(
            "{n} rebuilds of {} pairs: {:.3} ms wall, {:.3} ms CPU each",
            nl.n_pairs(),
            1e3 * t.elapsed().as_secs_f64() / n as f64,
            1e3 * (cpu_seconds() - c0) / n as f64
        );
        return;
    }
    let b0 = e.neighbor_builds();
    use granfault_core::parallel::cpu_clock;
    cpu_clock::set_share_profile(true);
    let caller0 = cpu_clock::thread_cpu_ns();
    let c0 = cpu_seconds();
    let k0 = cpu_ticks();
    let t = Instant::now();
    e.steps(steps).unwrap();
    let dt = t.elapsed().as_secs_f64();
    let cpu = cpu_seconds() - c0;
    let caller = cpu_clock::thread_cpu_ns() - caller0;
    let p = cpu_clock::take_share_profile();
    cpu_clock::set_share_profile(false);
    // the step in CPU time of each thread (stolen time does not count): serial part, shares,
    // and the critical path (serial + the longest share of each section)
    let per = |ns: u64| ns as f64 / steps as f64;
    let serial = caller.saturating_sub(p.caller_in_sections);
    println!(
        "cpu-clock profile per step (us): caller {:.2}, serial {:.2}, shares {:.2} (all threads), critical path {:.2}, sections {:.1}; {} fallbacks",
        1e-3 * per(caller),
        1e-3 * per(serial),
        1e-3 * per(p.shares),
        1e-3 * per(serial + p.longest_shares),
        p.sections as f64 / steps as f64,
        e.team_fallbacks()
    );
    eprintln!(
        "steal {:.1} % of the machine's CPU time",
        steal_percent(k0, cpu_ticks())
    );
    eprintln!(
        "builds/1k {:.1}",
        1000.0 * (e.neighbor_builds() - b0) as f64 / steps as f64
    );
    eprintln!(
        "team fallbacks to one thread (a busy machine) {}",
        e.team_fallbacks()
    );
    // a fingerprint of the final state: an optimisation that keeps the bits keeps this
    let mut hasher = std::collections::hash_map::DefaultHasher::new();
    std::hash::Hash::hash(&granfault_core::snapshot::to_bytes(e.state()), &mut hasher);
    eprintln!(
        "state fingerprint {:016x}",
        std::hash::Hasher::finish(&hasher)
    );
    println!(
        "{} spheres, {steps} steps, {threads} thr, {}: {:.3e} particle-steps/s wall, {:.3e} per CPU-second ({:.1} ns CPU per particle-step)",
        ns,
        v.name(),
        ns as f64 * steps as f64 / dt,
        ns as f64 * steps as f64 / cpu,
        1e9 * cpu / (ns as f64 * steps as f64)
    );
}

/// The prepared packing for LAMMPS: `atom_style sphere`, type 1 grains, 2 bottom plate (frozen),
/// 3 top plate (one rigid body under pressure and the spring drive), as granfault's bridge.
fn write_lammps(e: &Engine, dir: &std::path::Path, steps: u64) {
    use std::fmt::Write as _;
    let s = e.state();
    std::fs::create_dir_all(dir).unwrap();
    let (lx, ly) = (s.config.lx, s.config.ly);
    let zlo = s.pos.iter().map(|p| p.z).fold(f64::INFINITY, f64::min) - 2.0;
    let zhi = s.pos.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max) + 4.0;
    let mut d = String::new();
    writeln!(
        d,
        "granfault prepared fault\n\n{} atoms\n3 atom types\n",
        s.n_spheres()
    )
    .unwrap();
    writeln!(
        d,
        "0 {lx:.17} xlo xhi\n0 {ly:.17} ylo yhi\n{zlo:.17} {zhi:.17} zlo zhi\n\nAtoms # sphere\n"
    )
    .unwrap();
    let ty = |i: usize| {
        if i < s.n_grains {
            1
        } else if i < s.bodies[1].first {
            2
        } else {
            3
        }
    };
    for i in 0..s.n_spheres() {
        let dia = 2.0 * s.radius[i];
        let m = if i < s.n_grains { s.mass[i] } else { 1.0 };
        let rho = m / (std::f64::consts::PI / 6.0 * dia * dia * dia);
        let p = s.pos[i];
        writeln!(
            d,
            "{} {} {dia:.17} {rho:.17} {:.17} {:.17} {:.17}",
            i + 1,
            ty(i),
            p.x,
            p.y,
            p.z
        )
        .unwrap();
    }
    writeln!(d, "\nVelocities\n").unwrap();
    for i in 0..s.n_spheres() {
        let (v, w) = if i < s.n_grains {
            (s.vel[i], s.omega[i])
        } else {
            (granfault_core::Vec3::ZERO, granfault_core::Vec3::ZERO)
        };
        writeln!(
            d,
            "{} {:.17} {:.17} {:.17} {:.17} {:.17} {:.17}",
            i + 1,
            v.x,
            v.y,
            v.z,
            w.x,
            w.y,
            w.z
        )
        .unwrap();
    }
    std::fs::write(dir.join("fault.data"), d).unwrap();
    let c = &s.config.grain_grain;
    let gamma_n = granfault_core::contact::gamma_n(c.kn, 0.5, c.restitution);
    let script = format!(
        "units lj\natom_style sphere\ndimension 3\nboundary p p f\nnewton off\ncomm_modify vel yes\n\
         read_data fault.data\ngroup grains type 1\ngroup bottom type 2\ngroup top type 3\n\
         pair_style gran/hooke/history {kn} {kt} {gamma_n} 0.0 {mu} 1\npair_coeff * *\n\
         neighbor {skin} bin\nneigh_modify delay 0 every 1 check yes exclude type 3 3 exclude type 2 2\n\
         timestep {dt}\nvelocity bottom set 0.0 0.0 0.0\nset group bottom omega 0.0 0.0 0.0\n\
         fix freeze_bottom bottom freeze\nfix integrate grains nve/sphere\n\
         variable ntop equal $(count(top))\nvariable x0 equal $(xcm(top,x):%.17g)\nvariable xtop equal xcm(top,x)\n\
         variable fspring equal 1.0*(0.5*time-(v_xtop-v_x0))\nvariable fx_each equal v_fspring/v_ntop\n\
         variable fz_each equal {fz}/v_ntop\nfix drive top addforce v_fx_each 0.0 v_fz_each\n\
         fix plate top rigid/nve single force * on on on torque * off off off\n\
         thermo 1000\nrun {steps}\n",
        kn = c.kn,
        kt = c.kt,
        mu = c.mu,
        skin = s.config.skin,
        dt = s.config.dt,
        fz = -lx * ly,
    );
    std::fs::write(dir.join("in.lammps"), script).unwrap();
    eprintln!(
        "wrote {}/fault.data and in.lammps ({} spheres)",
        dir.display(),
        s.n_spheres()
    );
}
