"""Interface of the GroundMotionSource FMU: every variable once, in value-reference order.

The source plays the accelerogram shipped in its resources, scaled, as the ground acceleration
of IsolatedStructureEquipment in a system (``isolated_building.ssp``). Standard library only.
"""

from .variables import calculated, output, parameter

MODEL_NAME = "GroundMotionSource"
DESCRIPTION = ("Ground-motion source: plays the El Centro 1940 NS accelerogram shipped in its "
               "resources (linear interpolation at each communication point, 0 after the "
               "record's end), scaled by a factor")
#: the record shipped in resources/ (see isofmu.fmus: written from records/ by the build)
RECORD_FILE = "record.json"

VARIABLES = (
    output("ground_acceleration", "m/s2", "Acceleration",
           "a_g(t) = scale * record(t): linear interpolation of the record at the communication "
           "point, 0 after its end", depends=("scale",)),
    output("ground_acceleration_slope", "m/s3", "Jerk",
           "slope of scale * record over the record interval starting at the communication "
           "point (0 from the last sample on): connect it to the structure's "
           "ground_acceleration_slope for a first-order hold", depends=("scale",)),
    parameter("scale", 1.0, "factor applied to the record's values", "1"),
    calculated("peak_ground_acceleration", "m/s2", "Acceleration",
               "|scale| times the record's peak ground acceleration: the PGA of the output",
               ("scale",)),
    calculated("record_end_time", "s", "Time",
               "time of the record's last sample; the output is 0 after it", ()),
)
