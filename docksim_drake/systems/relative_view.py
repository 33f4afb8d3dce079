"""RelativeViewPublisher: poses a Meshcat sub-tree so that the target stays still."""

from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.systems.framework import EventStatus, LeafSystem


def relative_view_pose(X_WT0: RigidTransform, X_WT: RigidTransform) -> RigidTransform:
    """Pose X_VW of the world in the relative view V: V shows the scene as seen from
    the target, with the target held at its initial pose X_WT0 (so V ≡ W at t = 0).

    A point p_W of the scene is drawn at X_VW · p_W; for the target itself
    X_VW · X_WT = X_WT0 at every instant."""
    return X_WT0.multiply(X_WT.inverse())


class RelativeViewPublisher(LeafSystem):
    """Publishes the transform of the relative view's scene root to Meshcat, so that
    everything drawn under it in world coordinates (the bodies, the contact marker)
    appears with the target held still at its initial pose: the view of the HIL rig,
    whose reaction table (the target) does not move (thesis Fig. 4.3, right).

    .. pydrake_system::

        name: RelativeViewPublisher
        input_ports:
        - body_poses

    ``body_poses`` is a MultibodyPlant's body-poses port (``list[RigidTransform]``,
    X_WB by body index).  The target's initial pose X_WT0 is latched in the Context's
    abstract state by an initialization event; each publish (periodic at
    ``publish_period``, and forced) sets ``path`` to ``relative_view_pose(X_WT0, X_WT)``
    and records it when Meshcat is recording.
    """

    def __init__(self, meshcat, *, target_body_index, path: str, publish_period: float):
        super().__init__()
        self._meshcat = meshcat
        self._target_body = int(target_body_index)
        self._path = path
        self._body_poses_input = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._X_WT0_index = self.DeclareAbstractState(AbstractValue.Make(RigidTransform()))
        self.DeclareInitializationUnrestrictedUpdateEvent(self._latch_initial_pose)
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._publish)
        self.DeclareForcedPublishEvent(self._publish)

    def get_body_poses_input_port(self):
        return self._body_poses_input

    def initial_target_pose(self, context) -> RigidTransform:
        """X_WT0, as latched in `context`."""
        return context.get_abstract_state(self._X_WT0_index).get_value()

    def _latch_initial_pose(self, context, state):
        X_WT = self._body_poses_input.Eval(context)[self._target_body]
        state.get_mutable_abstract_state(self._X_WT0_index).set_value(RigidTransform(X_WT))
        return EventStatus.Succeeded()

    def _publish(self, context):
        X_WT = self._body_poses_input.Eval(context)[self._target_body]
        X_VW = relative_view_pose(self.initial_target_pose(context), X_WT)
        self._meshcat.SetTransform(self._path, X_VW, context.get_time())
        return EventStatus.Succeeded()
