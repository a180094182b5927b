# dora lockstep, written by bench/lockstep.py (dora_dataflow); run: dora run dataflow.yml
nodes:
  - id: master
    path: master.py
    args: --n 6 --ticks 3000 --warmup 20
    outputs: [tick]
    inputs:
      r0: r0/reply
      r1: r1/reply
      r2: r2/reply
      r3: r3/reply
      r4: r4/reply
      r5: r5/reply
  - id: r0
    path: replier.py
    inputs:
      tick: master/tick
    outputs: [reply]
  - id: r1
    path: replier.py
    inputs:
      tick: master/tick
    outputs: [reply]
  - id: r2
    path: replier.py
    inputs:
      tick: master/tick
    outputs: [reply]
  - id: r3
    path: replier.py
    inputs:
      tick: master/tick
    outputs: [reply]
  - id: r4
    path: replier.py
    inputs:
      tick: master/tick
    outputs: [reply]
  - id: r5
    path: replier.py
    inputs:
      tick: master/tick
    outputs: [reply]
