"""``nad-robot``: organization, vision and motion of one robot in one process (composed mode).

What is composed is the dataflow's ``ROBOT_SET`` (``nad.services.dataflow``); the members hand
each other their messages in memory and still publish everything on the bus
(``nad.services.runtime.composite``). A member's own options take its name as a prefix:
``--organization-goal deliver``, ``--vision-config FILE``, ``--motion-config FILE``.
"""
