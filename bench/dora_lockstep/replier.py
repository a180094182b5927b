"""dora lockstep replier: echo each ``tick`` input back on ``reply``; ends when the master's output closes.

Its arguments are ignored (bench/lockstep.py passes the run's result file, to find its processes).
"""

from dora import Node

node = Node()
for event in node:
    if event["type"] == "INPUT":
        node.send_output("reply", event["value"])
