//! Event handling of the driver: the mode change of each event kind (phase changes,
//! synchronisation, speed reversal, per-sprag contact changes) and the checks after any event.

use super::*;

/// A lifted sprag whose pocket push margin is within this of zero at an event is pushed with
/// the sprag whose push was located (rad of attitude): equal sprags cross together.
const PUSH_TOLERANCE_RAD: f64 = 1e-9;

/// A sprag that returns to the inner race (or is on it when Δω turns positive): wedges if
/// the inner race is overtaking (`overtaking`), rubs otherwise.
fn touch(
    eng: &mut Engine<'_>,
    tr: &mut Track,
    k: usize,
    t: f64,
    y: &[f64],
    shortest: &[bool],
    overtaking: bool,
) {
    let tt = &mut tr.sprags[k];
    if let Some(a) = tt.rub_since.take() {
        tt.rub_time += t - a;
    }
    if eng.mode.phase == Phase::Engaged && overtaking {
        // The loads of the sprags already on set the slot's ring deflection.
        eng.invalidate();
        eng.evaluate(t, y);
        eng.start_wedge(k, y[PSI], y[WI], w_outer(y));
        see_contact(eng, tr, t);
        if let Some(s) = tr.sync
            && tr.sprags[k].first_load.is_none()
        {
            tr.sprags[k].first_load = Some(t - s);
        }
        if shortest[k] {
            tr.first_stage_open = false;
        }
    } else {
        eng.mode.sprags[k].contact = Contact::Rubbing;
        tr.sprags[k].rub_since = Some(t);
    }
}

/// After a mode change the lift-off balance can jump (the Euler term follows the outer
/// ring's acceleration, which changes at the ramp's end, at release and whenever the clutch
/// torque jumps): a sign change that happens *at* the event is not a crossing the integrator
/// can see, so apply it here, until no sprag changes.
fn settle_contacts(eng: &mut Engine<'_>, tr: &mut Track, t: f64, y: &[f64], shortest: &[bool]) {
    // Each pass applies one change and re-evaluates (a change moves the others' balance).
    for _ in 0..=2 * eng.sprags.len() {
        eng.invalidate();
        eng.evaluate(t, y);
        let mut changed = false;
        for k in 0..eng.sprags.len() {
            // Only a jump counts: a balance within a hair of zero is an event's own crossing
            // (located to the event tolerance), which the event function handles.
            let band = 1e-6 * eng.sprags[k].lift.spring_moment_n_m;
            let moment = eng.kin[k].moment;
            let m = eng.mode.sprags[k];
            match m.contact {
                // Sprags that crossed their limit in the same step as the located event (equal
                // sprags cross together): the integrator sees only the first crossing.
                Contact::Wedged
                    if y[DW] > 0.0 && y[PSI] - m.psi_touch >= m.u_lim + m.limit_slack =>
                {
                    reach_limit(eng, tr, k, t, y);
                    changed = true;
                }
                Contact::Wedged
                    if y[DW] <= 0.0 && y[PSI] - m.psi_touch <= -UNLOAD_HYSTERESIS_RAD =>
                {
                    unload(eng, tr, k, t, y);
                    changed = true;
                }
                Contact::Lifted if moment > band => {
                    rebond(eng, tr, k, t, y, shortest);
                    changed = true;
                }
                Contact::Lifted
                    if eng.mode.phase == Phase::Engaged && y[DW] > 0.0 && {
                        let growth = eng.compliance.centrifugal_gap_growth_m(y[WI], w_outer(y));
                        // Equal sprags reach the pocket wall together: the integrator locates the
                        // first, the others sit at its crossing to the event tolerance.
                        eng.push_margin(k, y[PSI], growth) > -PUSH_TOLERANCE_RAD
                    } =>
                {
                    push(eng, tr, k, t, y, shortest);
                    changed = true;
                }
                Contact::Rubbing if moment < -band => {
                    detach(eng, tr, k, t, y);
                    changed = true;
                }
                _ => {}
            }
            if changed {
                break;
            }
        }
        if !changed {
            break;
        }
    }
}

/// A wedged sprag whose wind-up returned below zero: it rubs (the lift-off balance then
/// decides in the settle step whether its set lifts).
fn unload(eng: &mut Engine<'_>, tr: &mut Track, k: usize, t: f64, y: &[f64]) {
    tr.events.unload += 1;
    tr.episode(EpisodeKind::Unload, t, Some(k), y);
    eng.mode.sprags[k].contact = Contact::Rubbing;
    tr.sprags[k].rub_since = Some(t);
    eng.kin[k].x = 0.0;
    eng.kin[k].n_el = 0.0;
}

fn reach_limit(eng: &mut Engine<'_>, tr: &mut Track, k: usize, t: f64, y: &[f64]) {
    tr.events.limit_reached += 1;
    tr.episode(EpisodeKind::Limit, t, Some(k), y);
    eng.mode.sprags[k].contact = Contact::AtLimit;
    tr.sprags[k].limit_eps += 1;
    tr.sprags[k].limit_since = Some(t);
    if tr.first_stage_open {
        let v = tr.first_stage_margin.unwrap_or(1.0).min(0.0);
        tr.first_stage_margin = Some(v - if tr.sprags[k].limit_eps > 1 { 1.0 } else { 0.0 });
    }
}

/// The first sprag to take load after the first synchronisation starts the read-out of the
/// lock-up (a window entered before any sprag carries is not a lock-up).
fn see_contact(eng: &mut Engine<'_>, tr: &mut Track, t: f64) {
    if !eng.mode.contact_seen {
        tr.contact_time = Some(t);
    }
    eng.mode.contact_seen = true;
}

/// A lifted sprag pushed onto the inner race by its cage pocket (the cage follows the most
/// wound-up loaded sprag): it wedges at once, meeting the relative speed of the races.
fn push(eng: &mut Engine<'_>, tr: &mut Track, k: usize, t: f64, y: &[f64], shortest: &[bool]) {
    tr.events.pocket_push += 1;
    tr.episode(EpisodeKind::PocketPush, t, Some(k), y);
    touch(eng, tr, k, t, y, shortest, y[DW] > 0.0);
}

fn rebond(eng: &mut Engine<'_>, tr: &mut Track, k: usize, t: f64, y: &[f64], shortest: &[bool]) {
    tr.events.rebond += 1;
    tr.sprags[k].rebond += 1;
    tr.episode(EpisodeKind::Rebond, t, Some(k), y);
    if tr.sync.is_some() && tr.rebond_speed.is_none() && tr.lifted_at_sync > 0 {
        tr.rebond_speed = Some(w_outer(y));
    }
    touch(eng, tr, k, t, y, shortest, y[DW] > 0.0);
}

fn detach(eng: &mut Engine<'_>, tr: &mut Track, k: usize, t: f64, y: &[f64]) {
    tr.events.detach += 1;
    tr.sprags[k].detach += 1;
    tr.episode(EpisodeKind::Detach, t, Some(k), y);
    eng.mode.sprags[k].contact = Contact::Lifted;
    let tt = &mut tr.sprags[k];
    if let Some(a) = tt.rub_since.take() {
        tt.rub_time += t - a;
    }
}

/// Handles event `i` located at `t`: the mode change of its kind, then the checks that any
/// event may trigger (settling, pop-over, the cage's kinematics).
pub(super) fn handle_event(
    i: usize,
    t: f64,
    st: &mut Dopri5,
    eng: &mut Engine<'_>,
    tr: &mut Track,
    shortest: &[bool],
) {
    let y = st.y.clone();
    match i {
        EV_RAMP_END => on_ramp_end(t, st, eng, tr, &y),
        EV_RELEASE => {
            eng.mode.phase = Phase::Released;
            tr.release = Some(t);
            tr.events.release += 1;
            tr.episode(EpisodeKind::Release, t, None, &y);
        }
        EV_SYNC => on_sync(t, st, eng, tr, &y, shortest),
        EV_DW_UP => {
            tr.events.speed_forward += 1;
            // The located crossing is where the inner race starts to overtake, whatever the
            // sign of Δω there: the locator's point can sit a rounding error (≈ 1e-14 rad/s)
            // short of zero when Δω creeps up, and a sprag left rubbing there re-triggers the
            // same crossing at the same time until the step budget is spent.
            for k in 0..eng.sprags.len() {
                if eng.mode.sprags[k].contact == Contact::Rubbing {
                    touch(eng, tr, k, t, &y, shortest, true);
                }
            }
        }
        EV_DW_DOWN => on_speed_reversal(t, st, eng, tr, &y),
        _ => on_sprag_event(i, t, eng, tr, &y, shortest),
    }
    after_event(t, st, eng, tr, shortest);
}

/// End of the drive ramp: the outer ring is held at the overrun speed from here on.
fn on_ramp_end(t: f64, st: &mut Dopri5, eng: &mut Engine<'_>, tr: &mut Track, y: &[f64]) {
    tr.events.ramp_end += 1;
    tr.episode(EpisodeKind::RampEnd, t, None, y);
    // The drive holds the overrun speed exactly from here on.
    st.y[DW] = st.y[WI] - eng.sc.outer_speed_rad_s;
    eng.mode.phase = Phase::Driven;
    if !eng.mode.inner_held && st.y[WI] >= eng.sc.release_ratio * eng.sc.outer_speed_rad_s {
        eng.mode.phase = Phase::Released;
        tr.release = Some(t);
        tr.events.release += 1;
        tr.episode(EpisodeKind::Release, t, None, y);
    }
}

/// First synchronisation of the races: the engaged phase begins.
fn on_sync(
    t: f64,
    st: &mut Dopri5,
    eng: &mut Engine<'_>,
    tr: &mut Track,
    y: &[f64],
    shortest: &[bool],
) {
    let dw = y[DW];
    eng.mode.phase = Phase::Engaged;
    tr.sync = Some(t);
    tr.sync_speed = Some(w_outer(y));
    tr.dw_max = dw.max(0.0);
    tr.dw_max_t = Some(t);
    tr.events.first_sync += 1;
    tr.episode(EpisodeKind::FirstSync, t, None, y);
    st.y[PSI] = 0.0;
    let y = st.y.clone();
    tr.lifted_at_sync = eng
        .mode
        .sprags
        .iter()
        .filter(|m| m.contact == Contact::Lifted)
        .count() as u32;
    tr.first_stage_open = shortest.iter().any(|&b| !b);
    // Rubbing sprags start to wedge as the inner race overtakes (after the event, Δω ≥ 0).
    for (k, &is_short) in shortest.iter().enumerate() {
        if eng.mode.sprags[k].contact == Contact::Rubbing {
            let tt = &mut tr.sprags[k];
            if let Some(a) = tt.rub_since.take() {
                tt.rub_time += t - a;
            }
            eng.start_wedge(k, 0.0, y[WI], w_outer(&y));
            see_contact(eng, tr, t);
            tr.sprags[k].first_load = Some(0.0);
            if is_short {
                tr.first_stage_open = false;
            }
        }
    }
    eng.invalidate();
    set_energy_origin(tr, eng, t, &y);
}

/// Speed reversal (Δω turns negative): sprags at their limit re-grip, a popped set drops back.
fn on_speed_reversal(t: f64, st: &mut Dopri5, eng: &mut Engine<'_>, tr: &mut Track, y: &[f64]) {
    tr.events.speed_reversal += 1;
    let popped = eng.mode.saturated;
    if popped {
        eng.mode.saturated = false;
        tr.events.saturation_end += 1;
        if let Some(s) = tr.sat_since.take() {
            tr.sat_time += t - s;
        }
    }
    // A set that popped over has rolled past its limit: when the races stop slipping
    // its sprags drop back to their touch attitude under their springs instead of
    // unrolling elastically, so the elastic energy they held is lost in the flip
    // (booked as slip dissipation, the balance stays closed). A sprag that only
    // reached its limit while others still held re-grips where it is.
    eng.invalidate();
    eng.evaluate(t, y);
    let u_before = eng.elastic_energy();
    let mut any = false;
    for k in 0..eng.sprags.len() {
        let m = eng.mode.sprags[k];
        if m.contact == Contact::AtLimit {
            any = true;
            if popped {
                eng.start_wedge(k, y[PSI], y[WI], w_outer(y));
                eng.kin[k].n_el = 0.0;
                eng.kin[k].x = 0.0;
            } else {
                let sm = &mut eng.mode.sprags[k];
                sm.contact = Contact::Wedged;
                sm.psi_touch = y[PSI] - m.u_lim;
                sm.limit_slack = LIMIT_HYSTERESIS_RAD;
            }
            let tt = &mut tr.sprags[k];
            if let Some(a) = tt.limit_since.take() {
                tt.limit_time += t - a;
            }
        }
    }
    if popped {
        eng.invalidate();
        eng.evaluate(t, y);
        st.y[E_SLIP] += u_before - eng.elastic_energy();
    }
    if any {
        tr.episode(EpisodeKind::Regrip, t, None, y);
    }
}

/// A per-sprag event: rebond, detach, pocket push, unload or reaching the roll limit.
fn on_sprag_event(
    i: usize,
    t: f64,
    eng: &mut Engine<'_>,
    tr: &mut Track,
    y: &[f64],
    shortest: &[bool],
) {
    let k = (i - EV_SPRAG_BASE) / EV_PER_SPRAG;
    match (i - EV_SPRAG_BASE) % EV_PER_SPRAG {
        EV_REBOND => rebond(eng, tr, k, t, y, shortest),
        EV_DETACH => detach(eng, tr, k, t, y),
        EV_PUSH => push(eng, tr, k, t, y, shortest),
        EV_UNLOAD => unload(eng, tr, k, t, y),
        _ => reach_limit(eng, tr, k, t, y),
    }
}

/// The checks after any event: settling contacts, the end and start of a pop-over, and the
/// cage's kinematics.
fn after_event(t: f64, st: &mut Dopri5, eng: &mut Engine<'_>, tr: &mut Track, shortest: &[bool]) {
    settle_contacts(eng, tr, t, &st.y.clone(), shortest);
    // A sprag that joins while the set slips ends the pop-over: it carries load below its limit.
    if eng.mode.saturated && eng.mode.sprags.iter().any(|m| m.contact == Contact::Wedged) {
        eng.mode.saturated = false;
        tr.events.saturation_end += 1;
        if let Some(s) = tr.sat_since.take() {
            tr.sat_time += t - s;
        }
    }
    // Pop-over: every loaded sprag at its limit while the inner race still overtakes.
    if eng.mode.phase == Phase::Engaged && !eng.mode.saturated && st.y[DW] > 0.0 {
        let loaded: Vec<Contact> = eng
            .mode
            .sprags
            .iter()
            .map(|m| m.contact)
            .filter(|c| matches!(c, Contact::Wedged | Contact::AtLimit))
            .collect();
        if !loaded.is_empty() && loaded.iter().all(|&c| c == Contact::AtLimit) {
            eng.mode.saturated = true;
            tr.sat_eps += 1;
            tr.sat_since = Some(t);
            tr.events.saturation_start += 1;
            let y = st.y.clone();
            tr.episode(EpisodeKind::PopOver, t, None, &y);
        }
    }
    update_cage(st, eng, tr);
}

/// The cage starts or stops rolling with the wedged sprags: its speed changes from riding with
/// the outer ring to `ω_o + f Δω` (or back) in a perfectly plastic exchange with the rings
/// through the sprags (angular impulse P on the cage, `−a P` and `−b P` on the rings, with
/// the new kinematics a, b = 1 − a), so momentum is kept and the kinetic energy lost is
/// booked as cage dissipation.
fn update_cage(st: &mut Dopri5, eng: &mut Engine<'_>, tr: &mut Track) {
    let roll = eng.cage_should_roll();
    if roll == eng.mode.cage_rolling {
        return;
    }
    let y = st.y.clone();
    let e_before = eng.kinetic_energy(&y);
    let (w_i, w_o) = (y[WI], w_outer(&y));
    let w_c = w_o + eng.cage_share() * (w_i - w_o);
    eng.mode.cage_rolling = roll;
    let a = eng.cage_share();
    let b = 1.0 - a;
    let (ii, io, ic) = (
        eng.p.inner_inertia_kg_m2,
        eng.p.outer_inertia_kg_m2,
        eng.p.cage_inertia_kg_m2,
    );
    if ic > 0.0 && eng.mode.phase == Phase::Engaged && !eng.mode.inner_held {
        let p = (a * w_i + b * w_o - w_c) / (1.0 / ic + a * a / ii + b * b / io);
        let (wi2, wo2) = (w_i - a * p / ii, w_o - b * p / io);
        st.y[WI] = wi2;
        st.y[DW] = wi2 - wo2;
        let e_after = eng.kinetic_energy(&st.y);
        st.y[E_CAGE] += e_before - e_after;
    }
    tr.events.cage_mode += 1;
    eng.invalidate();
}
