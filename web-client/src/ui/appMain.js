// The one entry of every page: routes by path — /view/{id} (or view.html) the viewer, /upload
// the upload page, /staff.html?model=ID the staff page of a model (versions, layout, hot spots),
// /signin.html the sign-in page, /tokens.html the admins' token page,
// /compare?left=ID[@v]&right=ID[@v] (or compare.html) the compare view of two models or
// versions, anything else the model list — and loads only that page's code. The viewer's
// data (model, index, root chunks, Draco workers) starts loading here, before the viewer's
// bundle (three.js) is fetched and parsed (ViewerHeadStart.js).
import {
  compareMarkup,
  listMarkup,
  privateMarkup,
  signInMarkup,
  staffMarkup,
  tokensMarkup,
  uploadMarkup,
  viewerMarkup,
} from './pageMarkup.js';
import { ViewerHeadStart } from './ViewerHeadStart.js';

const path = location.pathname;
const titles = { list: 'Patina — models', viewer: 'Patina — viewer', upload: 'Patina — upload a scan', staff: 'Patina — staff', compare: 'Patina — compare', signin: 'Patina — sign in', tokens: 'Patina — tokens' };

async function route() {
  let page = 'list';
  if (path.startsWith('/view/') || path.endsWith('/view.html')) page = 'viewer';
  else if (path === '/upload' || path.endsWith('/upload.html')) page = 'upload';
  else if (path.endsWith('/staff.html')) page = 'staff';
  else if (path === '/compare' || path.endsWith('/compare.html')) page = 'compare';
  else if (path.endsWith('/signin.html')) page = 'signin';
  else if (path.endsWith('/tokens.html')) page = 'tokens';
  const headStart = page === 'viewer' ? new ViewerHeadStart() : null;
  document.title = titles[page];
  document.body.innerHTML = { list: listMarkup, viewer: viewerMarkup, upload: uploadMarkup, staff: staffMarkup, compare: compareMarkup, signin: signInMarkup, tokens: tokensMarkup }[page];
  if (page === 'viewer') {
    headStart.createContext(document.querySelector('canvas.main'));
    const { Viewer } = await import('./Viewer.js');
    const viewer = new Viewer(document.querySelector('.viewer'));
    try {
      await viewer.open(headStart);
    } catch (e) {
      if (!isPrivateModel(e)) throw e;
      showPrivatePage();
    }
  } else if (page === 'compare') {
    const { ComparePage } = await import('./ComparePage.js');
    await new ComparePage(document.querySelector('.compare')).start();
  } else if (page === 'staff') {
    const { StaffPage } = await import('./StaffPage.js');
    await new StaffPage(document.querySelector('main.staff')).start();
  } else if (page === 'signin') {
    const { SignInPage } = await import('./SignInPage.js');
    await new SignInPage(document.querySelector('main.signin')).start();
  } else if (page === 'tokens') {
    const { TokenPage } = await import('./TokenPage.js');
    await new TokenPage(document.querySelector('main.tokens')).start();
  } else if (page === 'upload') {
    const { UploadPage } = await import('./UploadPage.js');
    await new UploadPage(document.querySelector('main.upload')).start();
  } else {
    const { ModelList } = await import('./ModelList.js');
    await new ModelList(document.querySelector('main')).load();
  }
}

/** GET /api/models/{id} answered 401 "private" (ApiClient/worker messages: "<path>: 401 private: …"). */
function isPrivateModel(error) {
  return /^\/api\/models\/[^/:]+: 401 private:/.test(error?.message ?? '');
}

function showPrivatePage() {
  document.title = 'Patina — private model';
  document.body.innerHTML = privateMarkup;
  const link = document.querySelector('.private-model .sign-in');
  link.href = `/signin.html?next=${encodeURIComponent(location.pathname + location.search)}`;
}

route().catch((e) => {
  console.error(e);
  const line = document.querySelector('.compare-errors') ?? document.querySelector('.errors') ?? document.querySelector('p.error');
  if (line) {
    line.hidden = false;
    line.textContent = e.message;
  }
});
