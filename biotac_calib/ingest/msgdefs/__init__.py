"""Message definitions shipped as fallback for recordings that embed none.

File names are ``<package>__<Name>.msg``. ``sr_robot_msgs__Biotac.msg`` is the current
(2019+) Shadow definition; the older variants are kept under ``variants/``-style names
(``sr_robot_msgs__Biotac.2011.msg``, ``.2015.msg``) for tests and ``msg_dirs`` users.
"""
