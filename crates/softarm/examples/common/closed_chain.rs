//! The closed-section arm of the benchmarks and the instruction-count examples, written once
//! (included by `benches/model.rs`, `examples/hot_paths.rs` and `examples/forward_chain.rs`).

/// A chain of `n` closed-section triad modules (r_So 14.1, r_Si 2.5, r_C 8, r_ii 2, r_oi 3 mm,
/// E 17.324 kPa; alternately 20 mm with a 3 g tip body and 25 mm), as description text; n = 2 is
/// the benchmarks' `closed_2_modules` arm.
pub fn closed_chain_toml(n: usize) -> String {
    let mut text = format!(
        "name = \"closed-chain-{n}\"\ngravity_m_s2 = [0.0, -9.81, 0.0]\nsection = \"closed\"\n"
    );
    for k in 0..n {
        let (length_mm, mass_g, twist_deg) = if k % 2 == 0 {
            (20.0, 6.0, -31.2)
        } else {
            (25.0, 5.0, 2.4)
        };
        text += &format!(
            "\n[[module]]\nlength_mm = {length_mm:?}\nouter_radius_mm = 14.1\npassage_radius_mm = 2.5\n\
             youngs_modulus_kpa = 17.324\nmass_g = {mass_g:?}\ntwist_deg = {twist_deg:?}\n\
             [module.chamber_triad]\naxis_radius_mm = 8.0\ninner_radius_mm = 2.0\n\
             outer_radius_mm = 3.0\nbraid_angle_deg = 89.9\n"
        );
        if k % 2 == 0 {
            text += "[[module.tip_body]]\nmass_g = 3.0\noffset_mm = [0.0, 4.0, 0.0]\n";
        }
    }
    text
}
