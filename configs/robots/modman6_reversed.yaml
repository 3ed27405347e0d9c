name: modman6_reversed
description: "Six-dof arm with MedB connected in its reversed direction (output port to the upper arm) - bidirectional modules"
source: "section 3.1 (bidirectional modules); a test robot, not in the thesis"
chain: "00010-21114-00212-22224-00512-23112-00101"
