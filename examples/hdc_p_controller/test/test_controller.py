"""The controller against the uncertain cylinder: a 30 mm step from mid-stroke."""

from hdc_p_controller.controller import PController
from rclpy.parameter import Parameter

from fuzzy_hdc_ros.testing import assert_settles, assert_within

SETPOINT = 0.13  # m; the cylinder starts at rest at 0.1 m


def test_the_attainable_position_band_settles_within_2_mm(hdc_device):
    dev = hdc_device(params_file="config/hdc_uncertain.yaml", rate_hz=1000.0)
    dev.add_node(
        PController(
            namespace=dev.namespace,
            parameter_overrides=[
                Parameter("setpoint", value=SETPOINT),
                Parameter("kp", value=20.0),
            ],
        )
    )
    dev.advance(2.0)

    position = dev.history("position")
    # every position the uncertain cylinder can reach (the support, alpha = 0) ends up
    # within +-2 mm of the setpoint within a second, and stays there
    assert_settles(position, SETPOINT, 0.002, alpha=0.0, by=1.0)
    assert_within(position, SETPOINT - 0.002, SETPOINT + 0.002, alpha=0.0, after=1.0)
    assert abs(dev.state("position").core() - SETPOINT) < 1e-4
