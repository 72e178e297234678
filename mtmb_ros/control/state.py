"""What determines the future of a whole-body controller: :class:`ControllerState`, a fault-time snapshot's half."""

from typing import List, Tuple, TypedDict

import numpy as np


class ControllerState(TypedDict):
    """Copies of the controller's configuration and task references (``WholeBodyController.get_state``).

    Per hand (``hand_*``, ``contacts``), one entry in the controller's hand order.
    """

    q: np.ndarray
    v: np.ndarray
    foot_ref: List[Tuple[np.ndarray, np.ndarray]]       # (translation, rotation) of each foot's contact
    torso_ref: np.ndarray
    com_ref: np.ndarray
    hand_ref: List[np.ndarray]
    hand_vref: List[np.ndarray]
    hand_aref: List[np.ndarray]
    posture_ref: np.ndarray
    contacts: List[bool]
    hand_contact_ref: List[np.ndarray]
    hand_normal: List[np.ndarray]
    hand_rot_ref: List[Tuple[np.ndarray, np.ndarray]]   # (free-hand, in-contact) orientation references
