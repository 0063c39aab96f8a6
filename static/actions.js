// Small page actions, for every page:
// - a form that destroys something asks first: <form data-confirm="Delete ...?">. Without scripts the
//   form still works; the question is a guard against a slip of the thumb, not a permission.
// - a <button data-print> prints the page as a report (the print stylesheet in style.css).
// - a page with <meta name="reload-after-s"> (work in progress) reloads itself that often, but not while
//   a form on it is being filled in or held open: a reload would empty it. Without scripts a plain
//   refresh does it.
document.addEventListener("submit", (event) => {
  const form = event.target;
  if (!(form instanceof HTMLFormElement) || !form.dataset.confirm) return;
  if (!window.confirm(form.dataset.confirm)) event.preventDefault();
});
document.addEventListener("click", (event) => {
  const button = event.target instanceof Element ? event.target.closest("button[data-print]") : null;
  if (button) window.print();
});
const reloadAfter = document.querySelector('meta[name="reload-after-s"]');
if (reloadAfter) {
  const everyMs = (Number(reloadAfter.content) || 5) * 1000;
  let edited = false;
  document.addEventListener("input", () => { edited = true; });
  const reloadUnlessBusy = () => {
    const focused = document.activeElement instanceof Element && document.activeElement.closest("form");
    if (edited || focused || document.querySelector("details[open] form")) {
      window.setTimeout(reloadUnlessBusy, everyMs);
    } else {
      window.location.reload();
    }
  };
  window.setTimeout(reloadUnlessBusy, everyMs);
}
