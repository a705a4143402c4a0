"""Who watches the robot, stops it and corrects it: ``USERS`` names the users ``olaf interact
--user`` can build (the page's browser user is built by ``olaf serve`` itself)."""

from olaf.registry import Registry

USERS = Registry("user", {"simulated": "olaf.users.simulated:SimulatedUser",
                          "keyboard": "olaf.users.keyboard:KeyboardUser"})
