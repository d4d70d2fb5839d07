//! slider-core's stages tested alone, in one test binary (one link per build, which matters
//! for cold builds and for the mutation run): allocation against geometry and clarabel, the
//! realism allocation cases, the controllers against Eqs. 7-16 by hand, and PWM.

mod stages {
    mod allocation;
    mod controllers;
    mod pwm;
    #[allow(clippy::needless_range_loop)]
    mod realism_allocation;
}
