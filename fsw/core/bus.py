"""Software bus: typed publish/subscribe with a bounded queue per subscriber.

Like the cFS software bus, but in-process: a :class:`Topic` is declared once with its
payload type; every :class:`Subscription` has its own bounded FIFO and overflow policy:

* ``DROP_OLDEST`` — a full queue discards its oldest message to take the new one
  (a consumer wants the freshest data: attitude estimates, sensor samples);
* ``DROP_NEWEST`` — a full queue refuses the new message (a consumer must see every
  message it has, in order, e.g. a command queue).

Each drop is counted on the subscription (``dropped_oldest`` / ``dropped_newest``) and
on the bus. Payloads are passed **by reference**: a numpy array published is the very
object every subscriber receives, never a copy — a publisher must not modify an array
after publishing it (publish a fresh one each time).

Payloads are never ``None``, so ``Subscription.pop()`` returns ``None`` for "empty".
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from enum import StrEnum
from typing import Any, Generic, TypeVar

T = TypeVar("T")


class Overflow(StrEnum):
    """What a full subscriber queue does with a new message."""

    DROP_OLDEST = "drop_oldest"
    DROP_NEWEST = "drop_newest"


@dataclass(frozen=True, slots=True)
class Topic(Generic[T]):
    """A named message stream carrying payloads of one type (``isinstance``-checked)."""

    name: str
    payload_type: type[T]
    description: str = ""


class Subscription(Generic[T]):
    """One subscriber's bounded queue on one topic."""

    __slots__ = (
        "_append",
        "_popleft",
        "_queue",
        "bus",
        "delivered",
        "depth",
        "dropped_newest",
        "dropped_oldest",
        "name",
        "policy",
        "topic",
    )

    def __init__(self, bus: Bus, topic: Topic[T], depth: int, policy: Overflow, name: str) -> None:
        self.bus = bus
        self.topic = topic
        self.depth = depth
        self.policy = policy
        self.name = name
        self._queue: deque[T] = deque()
        self._append = self._queue.append
        self._popleft = self._queue.popleft
        self.delivered = 0
        self.dropped_oldest = 0
        self.dropped_newest = 0

    def _deliver(self, payload: T) -> None:
        if len(self._queue) >= self.depth:
            if self.policy is Overflow.DROP_NEWEST:
                self.dropped_newest += 1
                self.bus.dropped += 1
                return
            self._popleft()
            self.dropped_oldest += 1
            self.bus.dropped += 1
        self._append(payload)
        self.delivered += 1

    def pop(self) -> T | None:
        """The oldest queued message, or None when the queue is empty."""
        return self._popleft() if self._queue else None

    def drain(self) -> list[T]:
        """Every queued message, oldest first; the queue is left empty."""
        items = list(self._queue)
        self._queue.clear()
        return items

    def __len__(self) -> int:
        return len(self._queue)

    def __bool__(self) -> bool:
        return True


class Bus:
    """The software bus of one flight instance."""

    def __init__(self) -> None:
        self._topics: dict[str, Topic[Any]] = {}
        self._subs: dict[str, list[Subscription[Any]]] = {}
        #: messages published / dropped (all topics, all subscribers)
        self.published = 0
        self.dropped = 0

    def topic(self, name: str, payload_type: type[T], description: str = "") -> Topic[T]:
        """Declare a topic (or get it back: the same name must keep the same type)."""
        existing = self._topics.get(name)
        if existing is not None:
            if existing.payload_type is not payload_type:
                raise ValueError(
                    f"topic '{name}' is declared with payload {existing.payload_type.__name__}, "
                    f"not {payload_type.__name__}"
                )
            return existing
        if not isinstance(payload_type, type) or payload_type is type(None):
            raise ValueError(f"topic '{name}': payload_type {payload_type!r} must be a class")
        topic: Topic[T] = Topic(name, payload_type, description)
        self._topics[name] = topic
        self._subs[name] = []
        return topic

    def subscribe(
        self,
        topic: Topic[T],
        depth: int = 8,
        policy: Overflow | str = Overflow.DROP_OLDEST,
        name: str = "",
    ) -> Subscription[T]:
        """A new subscriber queue of ``depth`` >= 1 messages with overflow ``policy``."""
        self._check_topic(topic)
        if not isinstance(depth, int) or isinstance(depth, bool) or depth < 1:
            raise ValueError(f"subscription to '{topic.name}': depth = {depth!r}, expected >= 1")
        try:
            policy = Overflow(policy)
        except ValueError:
            raise ValueError(
                f"subscription to '{topic.name}': policy = {policy!r}, expected one of "
                f"{[p.value for p in Overflow]}"
            ) from None
        sub: Subscription[T] = Subscription(self, topic, depth, policy, name)
        self._subs[topic.name].append(sub)
        return sub

    def unsubscribe(self, sub: Subscription[Any]) -> None:
        self._subs[sub.topic.name].remove(sub)

    def publish(self, topic: Topic[T], payload: T) -> int:
        """Deliver ``payload`` (by reference) to every subscriber; returns how many took it.

        Raises:
            ValueError: ``payload`` is not an instance of the topic's type (nothing sent).
        """
        if not isinstance(payload, topic.payload_type):
            raise ValueError(
                f"publish on '{topic.name}': payload {type(payload).__name__} is not a "
                f"{topic.payload_type.__name__}"
            )
        subs = self._subs.get(topic.name)
        if subs is None or self._topics[topic.name] is not topic:
            self._check_topic(topic)
        self.published += 1
        taken = 0
        for sub in subs:  # type: ignore[union-attr]
            before = sub.delivered
            sub._deliver(payload)
            taken += sub.delivered - before
        return taken

    def _check_topic(self, topic: Topic[Any]) -> None:
        if self._topics.get(topic.name) is not topic:
            raise ValueError(f"topic '{topic.name}' is not declared on this bus")

    def topics(self) -> list[Topic[Any]]:
        return list(self._topics.values())

    def subscriptions(self, topic: Topic[Any]) -> list[Subscription[Any]]:
        return list(self._subs[topic.name])
