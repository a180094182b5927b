"""Write gesture.bvh: hands pressed together then pulled into the chest (devices/gestures.py), byte for byte the same each time.

python scenarios/self_collision/make_gesture.py
"""

from pathlib import Path

from ardoise.devices.gestures import clapping, write_bvh

if __name__ == "__main__":
    print(write_bvh(clapping(), Path(__file__).with_name("gesture.bvh")))
