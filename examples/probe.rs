use forestcl::bake::warm_start;
use forestcl::config::BakeSettings;
use forestcl::lattice::grid::Boundary;
use forestcl::lattice::omega::Omega;
use forestcl::solve::opencl::ClStepper;
use forestcl::solve::steady::run_to_steady;
use forestcl::solve::{Problem, Stepper};
use forestcl::voxels::builtin::builtin_crown;
use std::time::Instant;
fn main() {
    let settings = BakeSettings::default();
    let _ = forestcl::cl::runtime().unwrap();
    let (dims, nu) = builtin_crown(128);
    let medium = settings.bands[1].medium().unwrap();
    let omega = Omega::new(medium, settings.solver.transport, 1.0).unwrap();
    for j in [6, 0, 7] {
        let t = Instant::now();
        let f = warm_start(dims, &nu, medium.sigma_t(), j);
        let t1 = t.elapsed().as_secs_f64();
        let p = Problem::new(dims, nu.clone(), omega.clone(), Boundary::base(j), f);
        let t2 = t.elapsed().as_secs_f64();
        let mut st = ClStepper::new(&p).unwrap();
        st.finish().unwrap();
        let t3 = t.elapsed().as_secs_f64();
        let (s, _) = run_to_steady(&mut st, &p, &settings.solver, None, None).unwrap();
        let t4 = t.elapsed().as_secs_f64();
        st.step(20).unwrap();
        st.finish().unwrap();
        let t5 = t.elapsed().as_secs_f64();
        println!("B_{j}: warm {:.3} problem {:.3} stepper {:.3} solve {:.3} ({} steps, {:.1} ms/step) 20 steps {:.1} ms/step", t1, t2-t1, t3-t2, t4-t3, s.steps, (t4-t3)/s.steps as f64*1e3, (t5-t4)/20.0*1e3);
    }
}
