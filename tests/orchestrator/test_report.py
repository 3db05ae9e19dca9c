"""``cosim run all``'s summary: the vibration claims judged on one run of each scenario."""

from flexible_robot_cosim.orchestrator.reporting.report import _vibration_claims


def _metrics(rms, residual):
    return {s: {"rms_deflection": rms[s], "residual_deflection": residual[s]} for s in rms}


def test_a_vibration_claim_holds_when_every_pair_is_lower():
    rms = {"lqg-ekf": 0.0174, "lqg-flaekf": 0.0207, "fls-lqg-ekf": 0.0163,
           "fls-lqg-flaekf": 0.0190}
    residual = {"lqg-ekf": 0.0191, "lqg-flaekf": 0.0139, "fls-lqg-ekf": 0.0206,
                "fls-lqg-flaekf": 0.0130}
    found = {claim: (test, holds, numbers)
             for claim, test, holds, numbers in _vibration_claims(_metrics(rms, residual))}
    test, holds, numbers = found["FLS lowers the RMS tip deflection"]
    assert holds and test == ("RMS tip deflection of fls-lqg-ekf below lqg-ekf's, "
                              "fls-lqg-flaekf below lqg-flaekf's")
    assert numbers == ("fls-lqg-ekf 16.30 vs lqg-ekf 17.40 mm (-6.3%); "
                       "fls-lqg-flaekf 19.00 vs lqg-flaekf 20.70 mm (-8.2%)")
    assert not found["FLS lowers the residual deflection"][1]  # 20.6 > 19.1 mm with the EKF
    # fls-lqg-flaekf (19.0 mm) is above lqg-ekf (17.4 mm): not below every filter alone.
    assert not found["FLS suppresses vibration more than filtering does"][1]
    rms["fls-lqg-flaekf"] = 0.0170
    assert _vibration_claims(_metrics(rms, residual))[2][2] is True


def test_a_claim_whose_metric_a_run_could_not_give_is_left_out():
    rms = dict.fromkeys(("lqg-ekf", "lqg-flaekf", "fls-lqg-ekf", "fls-lqg-flaekf"), 0.02)
    residual = dict.fromkeys(rms, None)  # runs shorter than a side
    claims = [claim for claim, *_ in _vibration_claims(_metrics(rms, residual))]
    assert claims == ["FLS lowers the RMS tip deflection",
                      "FLS suppresses vibration more than filtering does"]
    assert _vibration_claims({"lqg-ekf": {"rms_deflection": 0.02}}) == []  # scenarios missing
