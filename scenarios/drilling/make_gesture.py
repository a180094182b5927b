"""Write gesture.bvh: the noisy drilling gesture (devices/gestures.py, seed 5), byte for byte the same each time.

python scenarios/drilling/make_gesture.py
"""

from pathlib import Path

from ardoise.devices.gestures import drilling, write_bvh

if __name__ == "__main__":
    print(write_bvh(drilling(seed=5), Path(__file__).with_name("gesture.bvh")))
